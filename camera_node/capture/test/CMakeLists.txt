# Tests against the simulator's GigE Vision cameras, in a private network namespace.
add_executable(camera_capture_test capture_test.cc ${PROJECT_SOURCE_DIR}/sim/gige/test/test_main.cc)
target_link_libraries(camera_capture_test PRIVATE asparagus_camera_capture asparagus_sim_gige
  asparagus_gige_test_util asparagus_test_support GTest::gtest)
asparagus_warnings(camera_capture_test)
# The client camera_capture_test kills mid-stream.
add_executable(camera_stream_client stream_client.cc)
target_link_libraries(camera_stream_client PRIVATE asparagus_camera_capture)
asparagus_warnings(camera_stream_client)
add_dependencies(camera_capture_test camera_stream_client)
target_compile_definitions(camera_capture_test PRIVATE STREAM_CLIENT="$<TARGET_FILE:camera_stream_client>")
gtest_discover_tests(camera_capture_test PROPERTIES TIMEOUT 60)

# Frame recordings in memory: round trips, a full disk, bad files, lockstep and realtime pacing.
add_executable(camera_frame_recording_test frame_recording_test.cc)
target_link_libraries(camera_frame_recording_test PRIVATE asparagus_camera_capture asparagus_mcap_testing GTest::gtest_main)
asparagus_warnings(camera_frame_recording_test)
gtest_discover_tests(camera_frame_recording_test PROPERTIES TIMEOUT 60)
