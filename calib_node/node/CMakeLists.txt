# The calib_node executable: wires the calibration library to DDS, configuration, the state file
# and time.
add_executable(calib_node calib_node_main.cc state_file.cc)
target_link_libraries(calib_node PRIVATE asparagus_calib asparagus_feature_msgs Threads::Threads)
asparagus_warnings(calib_node)
