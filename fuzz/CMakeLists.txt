# The libFuzzer targets (README.md here): only in a tree configured with -DASPARAGUS_FUZZ=ON, which
# scripts/fuzz.sh makes in build/fuzz. Each links the library code that decodes its input.
set(asparagus_fuzzers "")
add_library(asparagus_fuzz_support INTERFACE)
asparagus_headers(asparagus_fuzz_support PUBLIC fuzz_support.h)
function(asparagus_fuzzer name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE asparagus_fuzz_support ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  asparagus_warnings(${name})
  set(asparagus_fuzzers ${asparagus_fuzzers} ${name} PARENT_SCOPE)
endfunction()

asparagus_fuzzer(mcap_fuzzer asparagus_mcap)
asparagus_fuzzer(config_fuzzer asparagus_camera fusion_node_config_proto tracker_node_config_proto
  calib_node_config_proto supervisor_config_proto)
asparagus_fuzzer(dataset_fuzzer asparagus_dataset)
asparagus_fuzzer(calib_state_fuzzer asparagus_calib)
target_compile_definitions(calib_state_fuzzer PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_fuzzer(gige_frame_fuzzer asparagus_camera)
target_compile_definitions(gige_frame_fuzzer PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_fuzzer(frame_recording_fuzzer asparagus_camera asparagus_camera_capture asparagus_mcap)
target_compile_definitions(frame_recording_fuzzer PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# What a node does with a received sample (message_decoding.h), for msg_fuzzer, ground_tile_fuzzer
# and the seed writer.
add_library(asparagus_fuzz_messages STATIC message_decoding.cc)
target_link_libraries(asparagus_fuzz_messages PUBLIC asparagus_dds asparagus_feature_msgs asparagus_fusion
  asparagus_tracker asparagus_calib PRIVATE asparagus_fuzz_support)
asparagus_headers(asparagus_fuzz_messages PUBLIC message_decoding.h)
target_compile_definitions(asparagus_fuzz_messages PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(asparagus_fuzz_messages)
asparagus_fuzzer(msg_fuzzer asparagus_fuzz_messages)
asparagus_fuzzer(ground_tile_fuzzer asparagus_fuzz_messages)

# Writes the binary seeds of corpus/ (not a fuzzer).
add_executable(seed_writer seed_writer.cc)
target_link_libraries(seed_writer PRIVATE asparagus_fuzz_messages asparagus_mcap asparagus_camera_capture asparagus_frame_msgs)
target_compile_definitions(seed_writer PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(seed_writer)

add_custom_target(fuzzers DEPENDS ${asparagus_fuzzers})
