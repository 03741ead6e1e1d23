# The fusion_node executable: wires the fusion library to DDS, configuration and time.
add_executable(fusion_node fusion_node_main.cc)
target_link_libraries(fusion_node PRIVATE asparagus_fusion asparagus_dds)
asparagus_warnings(fusion_node)
