# recording: MCAP recordings of the system's topics and their replay (issue 33). The libraries are
# pure (no DDS, no clock); recording/node/ wires them to DDS (common/raw_dds.h) and files.
add_library(asparagus_mcap STATIC mcap_records.cc mcap_writer.cc mcap_reader.cc)
asparagus_headers(asparagus_mcap PUBLIC mcap.h mcap_records.h)
target_link_libraries(asparagus_mcap PRIVATE PkgConfig::LZ4 PkgConfig::ZSTD ZLIB::ZLIB)
asparagus_warnings(asparagus_mcap)

# The recorder's queue, files and counts; the replay's topics and pacing (timed and lockstep).
add_library(asparagus_recording STATIC channel_info.cc lockstep_replay.cc recorder.cc replay.cc)
target_link_libraries(asparagus_recording PUBLIC asparagus_mcap asparagus_common)
asparagus_headers(asparagus_recording PUBLIC channel_info.h lockstep_replay.h recorder.h replay.h)
asparagus_warnings(asparagus_recording)

# Files as MCAP sinks and sources.
add_library(asparagus_recording_io STATIC file_io.cc)
target_link_libraries(asparagus_recording_io PUBLIC asparagus_mcap)
asparagus_headers(asparagus_recording_io PUBLIC file_io.h)
asparagus_warnings(asparagus_recording_io)

# A sink in memory that fails like a full disk: for the tests of recording/ and of camera_node's
# frame recordings.
add_library(asparagus_mcap_testing INTERFACE)
asparagus_headers(asparagus_mcap_testing PUBLIC test/memory_sink.h)
target_link_libraries(asparagus_mcap_testing INTERFACE asparagus_mcap)

add_executable(recording_test test/lockstep_replay_test.cc test/mcap_test.cc test/recorder_test.cc test/replay_test.cc)
target_link_libraries(recording_test PRIVATE asparagus_recording asparagus_recording_io asparagus_mcap_testing
  asparagus_test_support GTest::gtest_main)
asparagus_warnings(recording_test)
gtest_discover_tests(recording_test)

# MB/s the writer and the recorder sustain on the main job's data, beside plain fwrite.
add_executable(recording_bench ${PROJECT_SOURCE_DIR}/tests/bench/recording_bench.cc)
target_link_libraries(recording_bench PRIVATE asparagus_recording asparagus_recording_io asparagus_harness
  asparagus_sample_messages benchmark::benchmark)
target_compile_definitions(recording_bench PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(recording_bench)
