# Tests of common/ and integration tests (several processes, real DDS, the simulator).
# Tests of one library live beside it (<node>/test/).
add_library(asparagus_test_support STATIC support/test_support.cc)
target_link_libraries(asparagus_test_support PUBLIC asparagus_dds GTest::gtest)
target_compile_definitions(asparagus_test_support PUBLIC ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_headers(asparagus_test_support PUBLIC support/test_support.h)
asparagus_warnings(asparagus_test_support)

# common/'s tests, and those of the tests' own support (support/test_support_test.cc).
add_executable(common_test common/clock_jump_test.cc common/command_line_test.cc common/config_test.cc
  common/deadline_sleep_test.cc common/features_test.cc common/geometry_test.cc common/frame_decode_test.cc
  common/lockstep_test.cc common/stamp_joiner_test.cc common/state_file_test.cc common/stats_test.cc common/worker_test.cc
  support/test_support_test.cc)
target_link_libraries(common_test PRIVATE asparagus_common asparagus_features asparagus_frame asparagus_test_support
  GTest::gtest_main opencv_imgproc)
target_compile_definitions(common_test PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(common_test)
gtest_discover_tests(common_test)

add_executable(contract_msgs_test common/contract_msgs_test.cc common/frame_msgs_test.cc)
target_link_libraries(contract_msgs_test PRIVATE asparagus_dds asparagus_frame_msgs GTest::gtest_main)
asparagus_warnings(contract_msgs_test)
gtest_discover_tests(contract_msgs_test)

add_executable(messages_test common/messages_test.cc)
target_link_libraries(messages_test PRIVATE asparagus_test_support GTest::gtest_main)
asparagus_warnings(messages_test)
gtest_discover_tests(messages_test PROPERTIES TIMEOUT 120)

add_executable(raw_dds_test common/raw_dds_test.cc common/topic_table_test.cc)
target_link_libraries(raw_dds_test PRIVATE asparagus_test_support asparagus_idl_schemas GTest::gtest_main)
asparagus_warnings(raw_dds_test)
gtest_discover_tests(raw_dds_test PROPERTIES TIMEOUT 120)

add_executable(tile_loss_test common/tile_loss_test.cc)
target_link_libraries(tile_loss_test PRIVATE asparagus_test_support GTest::gtest_main)
asparagus_warnings(tile_loss_test)
gtest_discover_tests(tile_loss_test PROPERTIES TIMEOUT 120)

add_executable(config_check_test common/config_check_test.cc)
target_link_libraries(config_check_test PRIVATE GTest::gtest_main)
target_compile_definitions(config_check_test PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CONFIG_CHECK_BINARY="$<TARGET_FILE:config_check>")
add_dependencies(config_check_test config_check)
asparagus_warnings(config_check_test)
gtest_discover_tests(config_check_test)

add_executable(supervisor_test deploy/supervisor_test.cc)
target_link_libraries(supervisor_test PRIVATE asparagus_supervisor GTest::gtest_main)
asparagus_warnings(supervisor_test)
gtest_discover_tests(supervisor_test)

# A wall-clock step on a real tracker_node (libfaketime), reported in its diagnostics.
find_file(ASPARAGUS_FAKETIME_LIB libfaketime.so.1 PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/faketime
          /usr/lib/faketime NO_DEFAULT_PATH)
add_executable(clock_jump_test deploy/clock_jump_test.cc)
target_link_libraries(clock_jump_test PRIVATE asparagus_test_support GTest::gtest_main)
target_compile_definitions(clock_jump_test PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ASPARAGUS_BINARY_DIR="${PROJECT_BINARY_DIR}" ASPARAGUS_FAKETIME_LIB="${ASPARAGUS_FAKETIME_LIB}")
add_dependencies(clock_jump_test tracker_node)
asparagus_warnings(clock_jump_test)
gtest_discover_tests(clock_jump_test PROPERTIES TIMEOUT 120)

# The error budget (deploy/eval/budget.h) on hand-made truths, and eval_budget's bad inputs.
add_executable(eval_budget_test deploy/eval_budget_test.cc)
target_link_libraries(eval_budget_test PRIVATE asparagus_eval asparagus_test_support GTest::gtest_main)
target_compile_definitions(eval_budget_test PRIVATE EVAL_BUDGET_BINARY="$<TARGET_FILE:eval_budget>"
  EVAL_TABLE_BINARY="$<TARGET_FILE:eval_table>")
add_dependencies(eval_budget_test eval_budget eval_table)
asparagus_warnings(eval_budget_test)
gtest_discover_tests(eval_budget_test)

add_executable(camera_node_test camera_node/camera_node_test.cc)
target_link_libraries(camera_node_test PRIVATE asparagus_test_support asparagus_camera asparagus_sim
  asparagus_sim_gige GTest::gtest)
target_compile_definitions(camera_node_test PRIVATE CAMERA_NODE_BINARY="$<TARGET_FILE:camera_node>")
add_dependencies(camera_node_test camera_node)
asparagus_warnings(camera_node_test)
gtest_discover_tests(camera_node_test PROPERTIES TIMEOUT 180)

add_executable(fusion_node_test fusion_node/fusion_node_test.cc)
target_link_libraries(fusion_node_test PRIVATE asparagus_test_support asparagus_camera asparagus_fusion
  asparagus_sim GTest::gtest_main)
target_compile_definitions(fusion_node_test PRIVATE FUSION_NODE_BINARY="$<TARGET_FILE:fusion_node>")
add_dependencies(fusion_node_test fusion_node)
asparagus_warnings(fusion_node_test)
gtest_discover_tests(fusion_node_test PROPERTIES TIMEOUT 120)

# The main job end to end on a short stretch of the lab bed (renders it on first use).
add_executable(pipeline_test e2e/pipeline_test.cc)
target_link_libraries(pipeline_test PRIVATE asparagus_test_support asparagus_eval asparagus_sim_dataset GTest::gtest_main)
target_compile_definitions(pipeline_test PRIVATE ASPARAGUS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(pipeline_test camera_node fusion_node tracker_node monitor supervisor sim_serve sim_render
  sim_odometry config_check asparagus_bridge ros2_listen)
asparagus_warnings(pipeline_test)
gtest_discover_tests(pipeline_test PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)

# tracker_node, then fusion_node, killed (SIGKILL) at a random instant of the lockstep main job: the
# same targets as without the kill (deploy/README.md, "Crash survival").
add_executable(crash_test e2e/crash_test.cc ${PROJECT_SOURCE_DIR}/tracker_node/node/checkpoint_file.cc)
target_link_libraries(crash_test PRIVATE asparagus_test_support asparagus_tracker asparagus_tracker_checkpoint_file
  asparagus_fusion GTest::gtest_main)
target_compile_definitions(crash_test PRIVATE ASPARAGUS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(crash_test camera_node fusion_node tracker_node monitor supervisor sim_serve sim_render
  sim_odometry config_check asparagus_bridge calib_node)
asparagus_warnings(crash_test)
gtest_discover_tests(crash_test PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)

# calib_node as a process: features of a rendered lab sequence (calib_node/test/rendered.cc, the
# calib_sim_test sequence) in, calibrations out, against the simulator truth.
add_executable(calib_node_test calib_node/calib_node_test.cc)
target_link_libraries(calib_node_test PRIVATE asparagus_test_support asparagus_calib_rendered asparagus_feature_msgs
  opencv_imgcodecs GTest::gtest_main)
target_compile_definitions(calib_node_test PRIVATE CALIB_NODE_BINARY="$<TARGET_FILE:calib_node>")
add_dependencies(calib_node_test calib_node)
asparagus_warnings(calib_node_test)
gtest_discover_tests(calib_node_test PROPERTIES TIMEOUT 120)
# run_system.sh runs calib_node too.
add_dependencies(pipeline_test calib_node)

# The system as several hosts in network namespaces against one host (deploy/run_multihost.sh).
# One ctest entry for the whole binary: its tests share one rendered bed and one single-host
# reference run (SetUpTestSuite), which gtest_discover_tests would repeat per test.
# How both multi-host tests run deploy/run_multihost.sh.
add_library(asparagus_multihost_script STATIC multihost/script_run.cc)
target_compile_definitions(asparagus_multihost_script PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ASPARAGUS_BUILD_DIR="${PROJECT_BINARY_DIR}")
asparagus_headers(asparagus_multihost_script PUBLIC multihost/script_run.h)
asparagus_warnings(asparagus_multihost_script)
add_executable(multihost_test multihost/multihost_test.cc)
target_link_libraries(multihost_test PRIVATE asparagus_multihost_script asparagus_fusion asparagus_test_support
  asparagus_mcap asparagus_recording_io protobuf::libprotobuf GTest::gtest_main)
add_dependencies(multihost_test sim_render sim_serve sim_odometry camera_node fusion_node tracker_node monitor
  supervisor config_check recorder replay)
asparagus_warnings(multihost_test)
add_test(NAME multihost_test COMMAND multihost_test)
set_tests_properties(multihost_test PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)

# A recorded lockstep run's tiles replayed from another host into fusion and the tracker
# (run_multihost.sh --record, --replay): the same hypotheses, tracks and targets.
add_executable(replay_multihost_test multihost/replay_multihost_test.cc)
target_link_libraries(replay_multihost_test PRIVATE asparagus_multihost_script asparagus_mcap asparagus_recording_io
  GTest::gtest_main)
add_dependencies(replay_multihost_test sim_render sim_serve sim_odometry camera_node fusion_node tracker_node monitor
  supervisor config_check recorder replay)
asparagus_warnings(replay_multihost_test)
add_test(NAME replay_multihost_test COMMAND replay_multihost_test)
set_tests_properties(replay_multihost_test PROPERTIES TIMEOUT 240 RUN_SERIAL TRUE)

# recorder and replay as processes over real DDS, their files read by the MCAP ecosystem's readers
# (node and the npm packages of tests/recording/mcap_check, installed by scripts/setup.sh).
# One sample of every topic's message (the recording tests and recording_bench).
add_library(asparagus_sample_messages STATIC recording/sample_messages.cc)
target_link_libraries(asparagus_sample_messages PUBLIC asparagus_dds)
asparagus_headers(asparagus_sample_messages PUBLIC recording/sample_messages.h)
asparagus_warnings(asparagus_sample_messages)
add_executable(recording_integration_test recording/recording_test.cc)
target_link_libraries(recording_integration_test PRIVATE asparagus_test_support asparagus_recording
  asparagus_recording_io asparagus_sample_messages asparagus_camera_capture GTest::gtest_main)
target_compile_definitions(recording_integration_test PRIVATE RECORDER_BINARY="$<TARGET_FILE:recorder>"
  REPLAY_BINARY="$<TARGET_FILE:replay>")
add_dependencies(recording_integration_test recorder replay)
asparagus_warnings(recording_integration_test)
gtest_discover_tests(recording_integration_test PROPERTIES TIMEOUT 180)

# The source tree's layering (which folder may include which): fails on an include across nodes or
# into an executable's folder.
add_executable(layering_test layering/layering_test.cc)
target_link_libraries(layering_test PRIVATE GTest::gtest_main)
target_compile_definitions(layering_test PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(layering_test)
gtest_discover_tests(layering_test)

# Every command prints its usage on --help (exit 0) and names a bad or incomplete option (exit 2).
add_test(NAME commands_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/commands/commands_test.sh ${PROJECT_BINARY_DIR}/bin)

# The systemd units verify (systemd-analyze), their opt-in real-time lines included.
add_test(NAME systemd_units_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy/systemd_units_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/bin)

# The monitoring tools (monitoring/): bridge, page, asparagus_top, ROS 2 interop.
add_subdirectory(monitoring)

# fuzz_short: every libFuzzer target of fuzz/ for 15 s from its seed corpus. scripts/fuzz.sh builds
# them with clang in their own tree (build/fuzz), so the ordinary build never waits for them; it
# exits 77 (skipped) when clang++ is absent. Serial: its build takes both cores.
if(NOT ASPARAGUS_FUZZ)
  add_test(NAME fuzz_short COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh 15)
  set_tests_properties(fuzz_short PROPERTIES LABELS fuzz_short TIMEOUT 1500 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
    ENVIRONMENT "ASPARAGUS_BUILD_DIR=${PROJECT_BINARY_DIR}")
endif()
