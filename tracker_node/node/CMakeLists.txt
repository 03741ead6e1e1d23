# The tracker_node executable: wires the tracker library to DDS, configuration and time.
add_executable(tracker_node tracker_node_main.cc)
target_link_libraries(tracker_node PRIVATE asparagus_tracker asparagus_dds)
asparagus_warnings(tracker_node)
