# Deployment tools: configuration checks for integrators.
add_executable(config_check tools/config_check.cc)
target_link_libraries(config_check PRIVATE asparagus_common camera_node_config_proto fusion_node_config_proto
  tracker_node_config_proto calib_node_config_proto)
asparagus_warnings(config_check)

asparagus_proto_library(supervisor_config_proto supervisor/supervisor_config.proto)
add_library(asparagus_supervisor STATIC supervisor/supervisor.cc)
target_link_libraries(asparagus_supervisor PUBLIC asparagus_common supervisor_config_proto)
asparagus_warnings(asparagus_supervisor)
add_executable(supervisor supervisor/supervisor_main.cc)
target_link_libraries(supervisor PRIVATE asparagus_supervisor)
asparagus_warnings(supervisor)

# Evaluation against the simulator's truth, and the monitor of a running system.
add_library(asparagus_eval STATIC eval/evaluation.cc)
target_link_libraries(asparagus_eval PUBLIC asparagus_common asparagus_sim)
asparagus_warnings(asparagus_eval)
add_executable(monitor monitor/monitor_main.cc)
target_link_libraries(monitor PRIVATE asparagus_eval asparagus_sim_dataset asparagus_dds opencv_imgproc opencv_imgcodecs)
asparagus_warnings(monitor)
