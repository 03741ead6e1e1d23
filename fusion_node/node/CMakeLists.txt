# The fusion_node executable: wires the fusion library to DDS, configuration, its state file and time.
add_executable(fusion_node fusion_node_main.cc state_file.cc)
target_link_libraries(fusion_node PRIVATE asparagus_fusion asparagus_dds asparagus_fusion_state_file)
asparagus_warnings(fusion_node)

# The executable's own header (state_file.h).
add_library(asparagus_fusion_state_file INTERFACE)
asparagus_headers(asparagus_fusion_state_file PUBLIC state_file.h)
