# The calib_node executable: wires the calibration library to DDS, configuration, the state file
# and time.
add_executable(calib_node calib_node_main.cc state_file.cc)
target_link_libraries(calib_node PRIVATE asparagus_calib asparagus_feature_msgs Threads::Threads)
asparagus_warnings(calib_node)

# The state file's faults (a full disk, a read-only folder).
add_executable(calib_node_state_test state_file_test.cc state_file.cc ${PROJECT_SOURCE_DIR}/calib_node/test/synthetic.cc)
target_link_libraries(calib_node_state_test PRIVATE asparagus_calib asparagus_test_support GTest::gtest_main)
asparagus_warnings(calib_node_state_test)
gtest_discover_tests(calib_node_state_test DISCOVERY_TIMEOUT 60)
