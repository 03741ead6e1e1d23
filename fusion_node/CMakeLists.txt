# fusion_node: the library (algorithm; no DDS, files or clock) and the executable that wires it.
asparagus_proto_library(fusion_node_config_proto fusion_node_config.proto)
asparagus_proto_library(fusion_state_proto fusion_state.proto)

# asparagus_fusion: tile synchronisation and hypothesis generation (issue 5, paper procedure 3).
# hypotheses.h is the API; internal/ holds its stages, one file each (seen by the library and, through
# asparagus_fusion_internal, by its tests only).
add_library(asparagus_fusion STATIC tile_sync.cc hypotheses.cc run_state.cc stage_figures.cc
  internal/arm_fit.cc internal/candidate.cc internal/crossings.cc internal/lines.cc internal/seen_cells.cc
  internal/segment.cc internal/select.cc internal/window.cc)
# One translation unit, so that the stages inline into each other as they did in one file.
set_target_properties(asparagus_fusion PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
target_link_libraries(asparagus_fusion PUBLIC asparagus_common fusion_node_config_proto fusion_state_proto
  opencv_core opencv_imgproc)
asparagus_headers(asparagus_fusion PUBLIC fusion_types.h hypotheses.h run_state.h stage_figures.h tile_sync.h)
asparagus_warnings(asparagus_fusion)
add_library(asparagus_fusion_internal INTERFACE)
asparagus_headers(asparagus_fusion_internal PUBLIC internal/arm_fit.h internal/candidate.h internal/crossings.h
  internal/lines.h internal/seen_cells.h internal/segment.h internal/select.h internal/window.h)
target_link_libraries(asparagus_fusion PRIVATE asparagus_fusion_internal)

# Ground tiles rendered from exact geometry (rays against spear cylinders), for tests and the
# benchmark.
add_library(asparagus_fusion_test_scene STATIC test/ray_scene.cc)
target_link_libraries(asparagus_fusion_test_scene PUBLIC asparagus_fusion)
asparagus_headers(asparagus_fusion_test_scene PUBLIC test/ray_scene.h)
asparagus_warnings(asparagus_fusion_test_scene)

add_executable(fusion_test test/tile_sync_test.cc test/hypotheses_test.cc test/stages_test.cc test/run_state_test.cc
  test/stage_figures_test.cc)
target_link_libraries(fusion_test PRIVATE asparagus_fusion_test_scene asparagus_fusion_internal GTest::gtest_main)
asparagus_warnings(fusion_test)
gtest_discover_tests(fusion_test)

add_executable(fusion_bench ${PROJECT_SOURCE_DIR}/tests/bench/fusion_bench.cc)
target_link_libraries(fusion_bench PRIVATE asparagus_fusion_test_scene benchmark::benchmark)
target_compile_definitions(fusion_bench PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(fusion_bench)

# Estimates mu_A, mu_l, sigma_l (fusion_node/README.md).
add_executable(fusion_calibrate tools/fusion_calibrate_main.cc)
target_link_libraries(fusion_calibrate PRIVATE asparagus_fusion_test_scene asparagus_harness)
target_compile_definitions(fusion_calibrate PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(fusion_calibrate)

# Figures of the issue's "Done when" for any preset, seed and size (fusion_node/README.md).
add_executable(fusion_sim_eval tools/fusion_sim_eval_main.cc)
target_link_libraries(fusion_sim_eval PRIVATE asparagus_harness calib_node_calibration_proto opencv_imgcodecs)
target_compile_definitions(fusion_sim_eval PRIVATE
  ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(fusion_sim_eval)

add_executable(fusion_sim_truth_test test/sim_truth_test.cc)
target_link_libraries(fusion_sim_truth_test PRIVATE asparagus_harness GTest::gtest_main)
target_compile_definitions(fusion_sim_truth_test PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(fusion_sim_truth_test)
gtest_discover_tests(fusion_sim_truth_test DISCOVERY_TIMEOUT 60)
