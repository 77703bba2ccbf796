find_package(GTest REQUIRED)
# Every tests/<module>_<topic>_test.cpp is part of the one test binary.
file(GLOB LEAPSCOPE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(leapscope_tests ${LEAPSCOPE_TEST_SOURCES})
target_link_libraries(leapscope_tests PRIVATE leapscope_app_core leapscope_navigation leapscope_datasets
  leapscope_renderer
  nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(leapscope_tests PRIVATE
  LEAPSCOPE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
include(GoogleTest)
gtest_discover_tests(leapscope_tests DISCOVERY_TIMEOUT 120)
