# The rendering library: no window system, no files but images.
add_library(leapscope_renderer STATIC
  volume.cpp
)
target_link_libraries(leapscope_renderer
  PUBLIC leapscope_options glm::glm TBB::tbb
  PRIVATE PkgConfig::OIIO)
