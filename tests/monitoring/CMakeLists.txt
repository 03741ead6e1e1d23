# The monitoring tools as processes over real DDS (monitoring/README.md, "Tests").
add_library(asparagus_monitoring_test_support STATIC monitoring_support.cc)
target_link_libraries(asparagus_monitoring_test_support PUBLIC asparagus_test_support asparagus_monitoring
  asparagus_dds Threads::Threads)
target_compile_definitions(asparagus_monitoring_test_support PUBLIC ASPARAGUS_BINARY_DIR="${PROJECT_BINARY_DIR}")
asparagus_headers(asparagus_monitoring_test_support PUBLIC monitoring_support.h)
asparagus_warnings(asparagus_monitoring_test_support)

add_executable(bridge_test bridge_test.cc)
target_link_libraries(bridge_test PRIVATE asparagus_monitoring_test_support GTest::gtest_main)
add_dependencies(bridge_test asparagus_bridge)
asparagus_warnings(bridge_test)
gtest_discover_tests(bridge_test PROPERTIES TIMEOUT 120)

# The page in headless Chromium (node, playwright-core of page_check/ and chromium: scripts/setup.sh).
add_executable(page_test page_test.cc)
target_link_libraries(page_test PRIVATE asparagus_monitoring_test_support GTest::gtest_main)
add_dependencies(page_test asparagus_bridge)
asparagus_warnings(page_test)
gtest_discover_tests(page_test PROPERTIES TIMEOUT 120)

add_executable(top_test top_test.cc)
target_link_libraries(top_test PRIVATE asparagus_monitoring_test_support GTest::gtest_main util)
add_dependencies(top_test asparagus_top)
asparagus_warnings(top_test)
gtest_discover_tests(top_test PROPERTIES TIMEOUT 60)

# ROS 2 interop: Cyclone DDS readers with rmw_cyclonedds' conventions against our Fast DDS writers,
# in a network namespace of their own (needs root; skipped without).
find_package(CycloneDDS REQUIRED)
idlc_generate(TARGET asparagus_ros2_types FILES ros2_interop/ros2_types.idl NO_TYPE_INFO DEFAULT_EXTENSIBILITY final)
add_library(asparagus_rmw_reader INTERFACE)
target_link_libraries(asparagus_rmw_reader INTERFACE CycloneDDS::ddsc)
asparagus_headers(asparagus_rmw_reader PUBLIC ros2_interop/rmw_reader.h)
add_executable(interop_publisher ros2_interop/interop_publisher.cc)
target_link_libraries(interop_publisher PRIVATE asparagus_dds)
target_compile_definitions(interop_publisher PRIVATE ASPARAGUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
asparagus_warnings(interop_publisher)
add_executable(ros2_interop_test ros2_interop/ros2_interop_test.cc)
target_link_libraries(ros2_interop_test PRIVATE asparagus_ros2_types asparagus_rmw_reader asparagus_test_support
  GTest::gtest_main)
target_compile_definitions(ros2_interop_test PRIVATE INTEROP_PUBLISHER_BINARY="$<TARGET_FILE:interop_publisher>")
add_dependencies(ros2_interop_test interop_publisher)
asparagus_warnings(ros2_interop_test)
# A ROS 2 subscriber's view of the running main job (pipeline_test runs it in the job's namespace).
add_executable(ros2_listen ros2_interop/ros2_listen.cc)
target_link_libraries(ros2_listen PRIVATE asparagus_ros2_types asparagus_rmw_reader)
asparagus_warnings(ros2_listen)
add_test(NAME ros2_interop_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ros2_interop/in_netns.sh $<TARGET_FILE:ros2_interop_test>)
set_tests_properties(ros2_interop_test PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)

# The bridge's throughput and CPU with the main job's topics at full rate (monitoring/README.md).
add_executable(bridge_load bridge_load.cc)
target_link_libraries(bridge_load PRIVATE asparagus_monitoring_test_support)
add_dependencies(bridge_load asparagus_bridge)
asparagus_warnings(bridge_load)
