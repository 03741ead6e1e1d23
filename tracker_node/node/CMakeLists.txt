# The tracker_node executable: wires the tracker library to DDS, configuration, its checkpoint
# file and time.
add_executable(tracker_node tracker_node_main.cc checkpoint_file.cc)
target_link_libraries(tracker_node PRIVATE asparagus_tracker asparagus_dds asparagus_tracker_checkpoint_file)
asparagus_warnings(tracker_node)

# The executable's own header (checkpoint_file.h), for it and its test.
add_library(asparagus_tracker_checkpoint_file INTERFACE)
asparagus_headers(asparagus_tracker_checkpoint_file PUBLIC checkpoint_file.h)

# The checkpoint file: round trip, and files cut short, foreign or of another format.
add_executable(tracker_node_checkpoint_test checkpoint_file_test.cc checkpoint_file.cc)
target_link_libraries(tracker_node_checkpoint_test PRIVATE asparagus_tracker asparagus_tracker_checkpoint_file
  asparagus_test_support GTest::gtest_main)
asparagus_warnings(tracker_node_checkpoint_test)
gtest_discover_tests(tracker_node_checkpoint_test DISCOVERY_TIMEOUT 60)
