# The tests' GigE helpers and main (the capture adaptor's tests use them too).
add_library(asparagus_gige_test_util INTERFACE)
asparagus_headers(asparagus_gige_test_util PUBLIC gige_test_util.h)

add_executable(sim_gige_test camera_server_test.cc test_main.cc)
target_link_libraries(sim_gige_test PRIVATE asparagus_sim_gige asparagus_gige_stream asparagus_gige_test_util
  GTest::gtest)
asparagus_warnings(sim_gige_test)
gtest_discover_tests(sim_gige_test PROPERTIES TIMEOUT 60)
