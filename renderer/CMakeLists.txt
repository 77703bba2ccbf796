# The small shared things every module uses (util/): one atomic save, one strict JSON reader, the
# file error, the progress callback, the spline. No module depends on another just to borrow one.
add_library(leapscope_util STATIC
  util/atomic_file.cpp
  util/json_reader.cpp
)
target_link_libraries(leapscope_util
  PUBLIC leapscope_options glm::glm nlohmann_json::nlohmann_json)

# The rendering library: no window system; images are written through OpenImageIO. Headers in
# detail/ are its internals, for its own files and its tests.
add_library(leapscope_renderer STATIC
  camera.cpp
  classified_table.cpp
  compositing.cpp
  first_hit.cpp
  gradient.cpp
  gradient_volume.cpp
  image.cpp
  leap_buffer.cpp
  leap_search.cpp
  ray_setup.cpp
  raycaster.cpp
  reslice.cpp
  transfer_function.cpp
  truth.cpp
  verify.cpp
  volume.cpp
)
target_link_libraries(leapscope_renderer
  PUBLIC leapscope_util leapscope_options glm::glm TBB::tbb
  PRIVATE PkgConfig::OIIO)

# The test seam of detail/testing.h: raycaster.cpp once more, with only the seam's entry point
# (LEAPSCOPE_TEST_SEAMS), for the test binary alone.
if(LEAPSCOPE_BUILD_TESTS)
  add_library(leapscope_renderer_test_seams OBJECT raycaster.cpp)
  target_compile_definitions(leapscope_renderer_test_seams PRIVATE LEAPSCOPE_TEST_SEAMS)
  target_link_libraries(leapscope_renderer_test_seams PRIVATE leapscope_options glm::glm TBB::tbb)
endif()
