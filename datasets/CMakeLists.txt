# Synthetic volumes and volume-file loaders.
add_library(leapscope_datasets STATIC
  placeholder.cpp
)
target_link_libraries(leapscope_datasets PUBLIC leapscope_renderer PRIVATE ZLIB::ZLIB nlohmann_json::nlohmann_json)
