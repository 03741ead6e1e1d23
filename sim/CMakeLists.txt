# sim: the simulated asparagus bed (issue 3). See sim/README.md.
asparagus_proto_library(asparagus_sim_proto sim.proto)

# The simulator proper: scene, rig, motion, rendering. Pure (no files, no clock; JPEG in memory).
add_library(asparagus_sim STATIC
  board.cc motion.cc odometry.cc render.cc rig.cc scene.cc sequence.cc soil.cc truth.cc)
target_link_libraries(asparagus_sim PUBLIC asparagus_common asparagus_sim_proto opencv_core
  Threads::Threads PRIVATE opencv_imgcodecs opencv_imgproc)
asparagus_headers(asparagus_sim PUBLIC board.h motion.h odometry.h random.h render.h rig.h scene.h sequence.h
  soil.h truth.h)
asparagus_warnings(asparagus_sim)

# The dataset format (sim/README.md): its one reader and checks, and the trigger schedule of a
# served dataset. Does files; needs only common/ and the truth's schema (camera_node's capture
# replays datasets with it).
add_library(asparagus_dataset STATIC dataset.cc trigger_schedule.cc)
target_link_libraries(asparagus_dataset PUBLIC asparagus_common asparagus_sim_proto opencv_core opencv_imgcodecs
  opencv_imgproc)
asparagus_headers(asparagus_dataset PUBLIC dataset.h trigger_schedule.h)
asparagus_warnings(asparagus_dataset)

# The simulator's writer of datasets.
add_library(asparagus_sim_dataset STATIC dataset_writer.cc)
target_link_libraries(asparagus_sim_dataset PUBLIC asparagus_sim asparagus_dataset)
asparagus_headers(asparagus_sim_dataset PUBLIC dataset_writer.h)
asparagus_warnings(asparagus_sim_dataset)

# The simulator's version: a hash of every source that shapes a rendered dataset.
file(GLOB sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/*.h
  ${CMAKE_CURRENT_SOURCE_DIR}/*.proto)
list(SORT sim_sources)
add_executable(sim_render sim_render_main.cc)
asparagus_generated_dir(sim_render sim_render_gen)
add_custom_command(OUTPUT ${sim_render_gen}/sim/sim_version.h
  COMMAND ${CMAKE_COMMAND} -DNAME=ASPARAGUS_SIM_VERSION "-DFILES=${sim_sources}"
          -DOUT=${sim_render_gen}/sim/sim_version.h -P ${PROJECT_SOURCE_DIR}/cmake/hash_sources.cmake
  DEPENDS ${sim_sources} ${PROJECT_SOURCE_DIR}/cmake/hash_sources.cmake
  COMMENT "sim: hashing the simulator's sources" VERBATIM)
target_sources(sim_render PRIVATE ${sim_render_gen}/sim/sim_version.h)
target_link_libraries(sim_render PRIVATE asparagus_sim_dataset)
asparagus_warnings(sim_render)

add_executable(sim_test
  test/board_test.cc test/dataset_test.cc test/geometry_test.cc test/motion_test.cc test/odometry_test.cc
  test/render_test.cc test/rig_test.cc test/scene_test.cc)
target_link_libraries(sim_test PRIVATE asparagus_sim_dataset opencv_imgproc opencv_calib3d
  GTest::gtest_main)
asparagus_headers(sim_test PRIVATE test/test_util.h)
asparagus_warnings(sim_test)
gtest_discover_tests(sim_test DISCOVERY_TIMEOUT 60)

add_executable(sim_bench bench/sim_bench.cc)
target_link_libraries(sim_bench PRIVATE asparagus_sim benchmark::benchmark)
asparagus_warnings(sim_bench)

# The GigE Vision server (another developer's part of issue 3).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/gige/CMakeLists.txt)
  add_subdirectory(gige)
endif()

# The harvester's wheel odometry on the simulated bed, over DDS (for the main job).
add_executable(sim_odometry tools/sim_odometry_main.cc)
target_link_libraries(sim_odometry PRIVATE asparagus_sim_dataset asparagus_dds)
asparagus_warnings(sim_odometry)
