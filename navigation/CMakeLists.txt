# Camera paths and flight control: distance fields, the lumen and its centreline, rotation-
# minimising camera frames, the flight controller and recorded paths; the wall's surface and
# what of it a flight has seen (coverage). No window dependency.
add_library(leapscope_navigation STATIC
  camera_path.cpp
  centerline.cpp
  coverage.cpp
  default_path.cpp
  distance_field.cpp
  flight.cpp
  lumen.cpp
  recorded_path.cpp
  wall_surface.cpp
)
target_link_libraries(leapscope_navigation
  PUBLIC leapscope_renderer)
# The shipped default path (shippedColonPath) is read from the source tree.
target_compile_definitions(leapscope_navigation PRIVATE
  LEAPSCOPE_DATA_DIR="${PROJECT_SOURCE_DIR}/datasets")
