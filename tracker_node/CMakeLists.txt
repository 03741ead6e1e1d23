# tracker_node: the library (algorithm; no DDS, files or clock) and the executable that wires it.
asparagus_proto_library(tracker_node_config_proto tracker_node_config.proto)
asparagus_proto_library(tracker_checkpoint_proto tracker_checkpoint.proto)

# asparagus_tracker: ego-motion, Kalman tracks, association, decisions (issue 6, paper section 3.3).
add_library(asparagus_tracker STATIC assignment.cc ego_motion.cc internal/kalman_stages.cc step_inputs.cc
  step_statistics.cc tracker.cc tracker_checkpoint.cc)
target_link_libraries(asparagus_tracker PUBLIC asparagus_common tracker_node_config_proto tracker_checkpoint_proto
  opencv_core opencv_imgproc opencv_video)
# The headers here are the API; internal/ holds the step's stages (seen by the library and, through
# asparagus_tracker_internal, by its tests only).
asparagus_headers(asparagus_tracker PUBLIC assignment.h ego_motion.h step_inputs.h step_statistics.h tracker.h)
asparagus_warnings(asparagus_tracker)
add_library(asparagus_tracker_internal INTERFACE)
asparagus_headers(asparagus_tracker_internal PUBLIC internal/kalman_stages.h)
target_link_libraries(asparagus_tracker PRIVATE asparagus_tracker_internal)

# Test inputs: a ground-truth row of spears, the rig's motion, noisy hypotheses, textured images.
add_library(asparagus_tracker_scenario STATIC test/scenario.cc)
target_link_libraries(asparagus_tracker_scenario PUBLIC asparagus_tracker)
asparagus_headers(asparagus_tracker_scenario PUBLIC test/scenario.h)
asparagus_warnings(asparagus_tracker_scenario)

add_executable(tracker_test test/assignment_test.cc test/ego_motion_test.cc test/kalman_stages_test.cc test/step_inputs_test.cc
  test/step_statistics_test.cc test/tracker_test.cc
  test/options_test.cc test/checkpoint_test.cc)
target_link_libraries(tracker_test PRIVATE asparagus_tracker_scenario asparagus_tracker_internal GTest::gtest_main)
target_compile_definitions(tracker_test PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(tracker_test)
gtest_discover_tests(tracker_test)

# The tracker on the simulator's ground truth (scenes, rig motion, harvest classes).
# And the ego-motion on fused images of rendered sequences (harness/sim_run.h).
add_executable(tracker_sim_test test/sim_truth_test.cc test/ego_motion_sim_test.cc)
target_link_libraries(tracker_sim_test PRIVATE asparagus_tracker asparagus_sim asparagus_harness GTest::gtest_main)
target_compile_definitions(tracker_sim_test PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(tracker_sim_test)
gtest_discover_tests(tracker_sim_test)

add_executable(tracker_bench ${PROJECT_SOURCE_DIR}/tests/bench/tracker_bench.cc node/checkpoint_file.cc)
target_link_libraries(tracker_bench PRIVATE asparagus_tracker_scenario asparagus_tracker_checkpoint_file
  benchmark::benchmark)
asparagus_warnings(tracker_bench)

# Ego-motion against the simulator's truth, per preset, speed and camera size.
add_executable(tracker_ego_motion_eval tools/ego_motion_eval_main.cc)
target_link_libraries(tracker_ego_motion_eval PRIVATE asparagus_tracker asparagus_harness opencv_imgcodecs)
target_compile_definitions(tracker_ego_motion_eval PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(tracker_ego_motion_eval)
