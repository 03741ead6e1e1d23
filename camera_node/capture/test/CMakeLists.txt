# Tests against the simulator's GigE Vision cameras, in a private network namespace.
add_executable(camera_capture_test capture_test.cc ${PROJECT_SOURCE_DIR}/sim/gige/test/test_main.cc)
target_link_libraries(camera_capture_test PRIVATE asparagus_camera_capture asparagus_sim_gige
  asparagus_gige_test_util GTest::gtest)
asparagus_warnings(camera_capture_test)
gtest_discover_tests(camera_capture_test PROPERTIES TIMEOUT 60)
