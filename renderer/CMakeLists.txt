# The small shared things every module uses (util/): one atomic save, one strict JSON reader, the
# file error, the progress callback, the spline. No module depends on another just to borrow one.
add_library(leapscope_util STATIC
  util/atomic_file.cpp
  util/json_reader.cpp
)
target_link_libraries(leapscope_util
  PUBLIC leapscope_options glm::glm nlohmann_json::nlohmann_json)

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
  PUBLIC leapscope_util leapscope_options glm::glm TBB::tbb
  PRIVATE PkgConfig::OIIO)
