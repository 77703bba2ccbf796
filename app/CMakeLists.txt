# Everything below the window: scene files and the headless commands, shared by the
# executable and the tests.
add_library(leapscope_app_core STATIC
  bench.cpp
  commands.cpp
  plot.cpp
  scene.cpp
  tradeoff.cpp
)
target_link_libraries(leapscope_app_core
  PUBLIC leapscope_navigation leapscope_datasets leapscope_renderer
  PRIVATE nlohmann_json::nlohmann_json CLI11::CLI11 PkgConfig::OIIO)

# Shipped data (the default recorded path) is read from the source tree.
target_compile_definitions(leapscope_app_core PRIVATE LEAPSCOPE_DATA_DIR="${PROJECT_SOURCE_DIR}/datasets")

add_executable(leapscope main.cpp)
target_link_libraries(leapscope PRIVATE leapscope_app_core)
