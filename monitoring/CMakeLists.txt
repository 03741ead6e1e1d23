# monitoring: live views of the running system (issue 35). The library is the logic (Foxglove
# protocol messages, per-client send queues, the nodes' and topics' states, the page's model, the
# terminal screen) without sockets, DDS entities or clock; monitoring/node/ wires it.
find_package(nlohmann_json 3 REQUIRED)

add_library(asparagus_monitoring STATIC decode.cc foxglove_protocol.cc node_table.cc page_model.cc send_queue.cc
  top_view.cc topic_health.cc)
asparagus_headers(asparagus_monitoring PUBLIC decode.h foxglove_protocol.h node_table.h page_model.h send_queue.h
  top_view.h topic_health.h)
target_link_libraries(asparagus_monitoring PUBLIC asparagus_dds opencv_core nlohmann_json::nlohmann_json)
asparagus_warnings(asparagus_monitoring)

add_executable(monitoring_test test/foxglove_protocol_test.cc test/node_table_test.cc test/page_model_test.cc
  test/send_queue_test.cc test/top_view_test.cc test/decode_test.cc)
target_link_libraries(monitoring_test PRIVATE asparagus_monitoring GTest::gtest_main)
asparagus_warnings(monitoring_test)
gtest_discover_tests(monitoring_test)

add_subdirectory(node)

# The bridge's per-sample work beside a plain copy (tests/bench/monitoring_bench.cc).
add_executable(monitoring_bench ${PROJECT_SOURCE_DIR}/tests/bench/monitoring_bench.cc)
target_link_libraries(monitoring_bench PRIVATE asparagus_monitoring benchmark::benchmark)
asparagus_warnings(monitoring_bench)
