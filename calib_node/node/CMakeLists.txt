# The calib_node executable: wires the calibration library to DDS, configuration, the state file
# and time.
add_executable(calib_node calib_node_main.cc state_file.cc)
target_link_libraries(calib_node PRIVATE asparagus_calib asparagus_feature_msgs asparagus_calib_state_file
  Threads::Threads)
asparagus_warnings(calib_node)

# The executable's own header (state_file.h), for it and its test.
add_library(asparagus_calib_state_file INTERFACE)
asparagus_headers(asparagus_calib_state_file PUBLIC state_file.h)

# The state file's faults (a full disk, a read-only folder).
add_executable(calib_node_state_test state_file_test.cc state_file.cc)
target_link_libraries(calib_node_state_test PRIVATE asparagus_calib_synthetic asparagus_calib_state_file
  asparagus_test_support GTest::gtest_main)
asparagus_warnings(calib_node_state_test)
gtest_discover_tests(calib_node_state_test DISCOVERY_TIMEOUT 60)
