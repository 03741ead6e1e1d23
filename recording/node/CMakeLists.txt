# recorder and replay: the recording library wired to DDS (common/raw_dds.h) and files.
add_executable(recorder recorder_main.cc)
target_link_libraries(recorder PRIVATE asparagus_recording asparagus_recording_io asparagus_dds)
asparagus_warnings(recorder)

add_executable(replay replay_main.cc)
target_link_libraries(replay PRIVATE asparagus_recording asparagus_recording_io asparagus_dds)
asparagus_warnings(replay)
