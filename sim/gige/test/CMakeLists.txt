add_executable(sim_gige_test camera_server_test.cc test_main.cc)
target_link_libraries(sim_gige_test PRIVATE asparagus_sim_gige GTest::gtest)
asparagus_warnings(sim_gige_test)
gtest_discover_tests(sim_gige_test PROPERTIES TIMEOUT 60)
