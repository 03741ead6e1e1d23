# The shared simulation harness (sim_run.h): sim renders, camera_node's pipeline maps and warps,
# fusion fuses, hypotheses matched to the simulator's truth. For the nodes' tests and tools.
add_library(asparagus_harness STATIC sim_run.cc)
target_link_libraries(asparagus_harness PUBLIC asparagus_fusion asparagus_camera asparagus_sim)
asparagus_headers(asparagus_harness PUBLIC sim_run.h)
asparagus_warnings(asparagus_harness)
