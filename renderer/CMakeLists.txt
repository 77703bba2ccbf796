# The rendering library: no window system; images are written through OpenImageIO.
add_library(leapscope_renderer STATIC
  camera.cpp
  image.cpp
  leap_buffer.cpp
  raycaster.cpp
  transfer_function.cpp
  verify.cpp
  volume.cpp
)
target_link_libraries(leapscope_renderer
  PUBLIC leapscope_options glm::glm TBB::tbb
  PRIVATE PkgConfig::OIIO)
