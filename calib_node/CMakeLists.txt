# calib_node: the library (algorithm; no DDS, files or clock) and the executable that wires it.
asparagus_proto_library(calib_node_config_proto calib_node_config.proto)
asparagus_proto_library(calib_node_calibration_proto calibration.proto)

# asparagus_calib: features, structure from motion with bundle adjustment (Ceres), ground plane,
# the online calibrator with its checks and drift watch, persistence, offline intrinsics.
# Its API is the headers in this folder; internal/ holds the solve's stages and helpers.
add_library(asparagus_calib STATIC
  calibration.cc calibrator.cc feature_check.cc feeder.cc ground_plane.cc intrinsics.cc solver.cc
  internal/bundle_adjustment.cc internal/keypoints.cc internal/matching.cc internal/rig_frame.cc
  internal/structure.cc internal/tracks.cc)
target_link_libraries(asparagus_calib PUBLIC asparagus_common asparagus_features calib_node_config_proto
  calib_node_calibration_proto opencv_core opencv_features2d opencv_calib3d opencv_imgproc
  Ceres::ceres)
asparagus_headers(asparagus_calib PUBLIC calibration.h calibrator.h feature_check.h feeder.h ground_plane.h
  intrinsics.h solver.h)
asparagus_warnings(asparagus_calib)
# The solve's stages, for the library and its tests only.
add_library(asparagus_calib_internal INTERFACE)
asparagus_headers(asparagus_calib_internal PUBLIC internal/bundle_adjustment.h internal/instant_assembler.h
  internal/keypoints.h internal/matching.h internal/rig_frame.h internal/structure.h internal/tracks.h)
target_link_libraries(asparagus_calib PRIVATE asparagus_calib_internal)

# Test inputs: synthetic rigs and features (test/synthetic.h); rendered lab sequences (test/rendered.h).
add_library(asparagus_calib_synthetic STATIC test/synthetic.cc)
target_link_libraries(asparagus_calib_synthetic PUBLIC asparagus_calib)
asparagus_headers(asparagus_calib_synthetic PUBLIC test/synthetic.h)
asparagus_warnings(asparagus_calib_synthetic)
add_library(asparagus_calib_rendered STATIC test/rendered.cc)
target_link_libraries(asparagus_calib_rendered PUBLIC asparagus_calib_synthetic asparagus_camera asparagus_sim)
asparagus_headers(asparagus_calib_rendered PUBLIC test/rendered.h)
asparagus_warnings(asparagus_calib_rendered)

# The tools' own header (writing a rig config).
add_library(asparagus_calib_tool_headers INTERFACE)
asparagus_headers(asparagus_calib_tool_headers PUBLIC tools/write_rig.h)

# Offline intrinsics from chessboard images, written into a rig config.
add_executable(calib_intrinsics tools/intrinsics_main.cc)
target_link_libraries(calib_intrinsics PRIVATE asparagus_calib asparagus_calib_tool_headers opencv_imgcodecs)
asparagus_warnings(calib_intrinsics)

# A rig config displaced as a field deployment starts from (end-to-end checks of the online
# calibration in deploy/run_system.sh --rig-perturbation).
add_executable(calib_perturb_rig tools/perturb_rig_main.cc)
target_link_libraries(calib_perturb_rig PRIVATE asparagus_common asparagus_calib_tool_headers)
asparagus_warnings(calib_perturb_rig)

# The online calibration offline on a dataset (sim/README.md's format) against its truth, or a
# persisted calibration compared with it.
add_executable(calib_dataset_eval tools/dataset_eval_main.cc)
target_link_libraries(calib_dataset_eval PRIVATE asparagus_calib asparagus_calib_tool_headers asparagus_camera
  asparagus_sim_dataset camera_node_config_proto opencv_imgproc)
target_compile_definitions(calib_dataset_eval PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(calib_dataset_eval)

# The tools' --help and bad options, and calib_dataset_eval on another renderer's dataset layout.
add_test(NAME calib_tools COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/tools_test.sh $<TARGET_FILE:sim_render>
  $<TARGET_FILE:calib_dataset_eval> $<TARGET_FILE:calib_intrinsics> $<TARGET_FILE:calib_perturb_rig>)

add_executable(calib_test
  test/calibration_test.cc test/ground_plane_test.cc test/solver_test.cc test/solver_stages_test.cc
  test/calibrator_test.cc test/feeder_test.cc test/instant_assembler_test.cc test/intrinsics_test.cc)
target_link_libraries(calib_test PRIVATE asparagus_calib_synthetic asparagus_calib_internal GTest::gtest_main)
asparagus_warnings(calib_test)
gtest_discover_tests(calib_test DISCOVERY_TIMEOUT 60)

# Against simulator truth: features of rendered images (sim presets lab, farm, calib).
add_executable(calib_sim_test test/sim_calibration_test.cc)
target_link_libraries(calib_sim_test PRIVATE asparagus_calib_rendered opencv_imgcodecs GTest::gtest_main)
asparagus_warnings(calib_sim_test)
gtest_discover_tests(calib_sim_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
