# camera_node: the library (algorithm; no DDS, files or clock) and the executable that wires it.
asparagus_proto_library(camera_node_config_proto camera_node_config.proto learned_model.proto)

# asparagus_camera: decoding, probability maps and the ground warp (issue 4, paper procedures 1, 2).
add_library(asparagus_camera STATIC probability_map.cc ground_warp.cc camera_pipeline.cc feature_slots.cc)
target_link_libraries(asparagus_camera PUBLIC asparagus_common asparagus_frame camera_node_config_proto
  opencv_core opencv_imgproc)
asparagus_headers(asparagus_camera PUBLIC camera_pipeline.h feature_slots.h ground_warp.h probability_map.h)
asparagus_warnings(asparagus_camera)
# sqrt without errno vectorises (the PCA maps' gamma 1.5); nothing here reads errno.
set_source_files_properties(probability_map.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)


# Tools (read files): the map of any image, training of LEARNED, the separation table.
add_library(asparagus_camera_tools STATIC tools/evaluation.cc tools/image_input.cc)
target_link_libraries(asparagus_camera_tools PUBLIC asparagus_camera opencv_imgcodecs PRIVATE asparagus_dataset)
asparagus_headers(asparagus_camera_tools PUBLIC tools/evaluation.h tools/image_input.h)
asparagus_warnings(asparagus_camera_tools)
foreach(tool camera_map camera_train camera_separation)
  add_executable(${tool} tools/${tool}_main.cc)
  target_link_libraries(${tool} PRIVATE asparagus_camera_tools)
  asparagus_warnings(${tool})
endforeach()
# camera_map's defaults are the shipped field config's (deploy/config/camera_node.pbtxt).
target_compile_definitions(camera_map PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(camera_bench ${PROJECT_SOURCE_DIR}/tests/bench/camera_bench.cc)
target_link_libraries(camera_bench PRIVATE asparagus_camera asparagus_camera_capture opencv_calib3d benchmark::benchmark)
target_compile_definitions(camera_bench PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(camera_bench)

# The test camera and region of the camera library's tests.
add_library(asparagus_camera_test_scene INTERFACE)
target_link_libraries(asparagus_camera_test_scene INTERFACE asparagus_camera)
asparagus_headers(asparagus_camera_test_scene PUBLIC test/test_scene.h)

add_executable(camera_test test/probability_map_test.cc test/ground_warp_test.cc
  test/pipeline_test.cc test/evaluation_test.cc test/feature_slots_test.cc)
target_link_libraries(camera_test PRIVATE asparagus_camera_tools asparagus_camera_test_scene GTest::gtest_main)
target_compile_definitions(camera_test PRIVATE MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")
asparagus_warnings(camera_test)
gtest_discover_tests(camera_test)
add_subdirectory(capture)

# The steady-state frame path allocates nothing (a counting malloc: its own executable).
add_executable(camera_allocation_test test/allocation_test.cc)
target_link_libraries(camera_allocation_test PRIVATE asparagus_camera asparagus_camera_test_scene asparagus_dds
  GTest::gtest_main)
target_compile_definitions(camera_allocation_test PRIVATE MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")
asparagus_warnings(camera_allocation_test)
gtest_discover_tests(camera_allocation_test)

# Maps against simulator truth (renders a short labelled sequence with sim_render).
add_executable(camera_sim_truth_test test/sim_truth_test.cc)
target_link_libraries(camera_sim_truth_test PRIVATE asparagus_camera_tools GTest::gtest_main)
target_compile_definitions(camera_sim_truth_test PRIVATE SIM_RENDER="$<TARGET_FILE:sim_render>"
  MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")
add_dependencies(camera_sim_truth_test sim_render)
asparagus_warnings(camera_sim_truth_test)
gtest_discover_tests(camera_sim_truth_test)
# camera_map run as a user runs it, on bad and unusual images.
add_executable(camera_map_test test/camera_map_test.cc)
target_link_libraries(camera_map_test PRIVATE asparagus_camera_tools GTest::gtest_main)
target_compile_definitions(camera_map_test PRIVATE CAMERA_MAP="$<TARGET_FILE:camera_map>"
  MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")
add_dependencies(camera_map_test camera_map camera_train camera_separation)
asparagus_warnings(camera_map_test)
gtest_discover_tests(camera_map_test)
add_subdirectory(node)
