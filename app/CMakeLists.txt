# Everything below the window: scene files, the command line and the headless commands,
# shared by the executable and the tests. Nothing here includes app/fly/.
add_library(leapscope_app_core STATIC
  bench.cpp
  command_line.cpp
  command_options.cpp
  commands.cpp
  coverage_command.cpp
  findings.cpp
  findings_command.cpp
  key_image.cpp
  movie_command.cpp
  movie_writer.cpp
  plot.cpp
  scene.cpp
  tradeoff.cpp
  slice_command.cpp
  soak.cpp
  text.cpp
  volume_info.cpp
)
target_link_libraries(leapscope_app_core
  PUBLIC leapscope_navigation leapscope_datasets leapscope_renderer CLI11::CLI11
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::OIIO PkgConfig::LIBAV)

# The fly-through's parts that need no window (the `fly` command, keys, numbered files, the
# render worker, navigation set-up, the slice views' mappings, coverage): unit-tested in leapscope_tests.
add_library(leapscope_fly_core STATIC
  fly/coverage_view.cpp
  fly/findings_session.cpp
  fly/fly_command.cpp
  fly/keys.cpp
  fly/movie_recorder.cpp
  fly/navigation_setup.cpp
  fly/numbered_file.cpp
  fly/render_worker.cpp
  fly/slice_views.cpp
)
target_link_libraries(leapscope_fly_core PUBLIC leapscope_app_core)

# The executable: cmd/leapscope.cpp assembles the command line from both.
add_executable(leapscope cmd/leapscope.cpp)
target_link_libraries(leapscope PRIVATE leapscope_app_core leapscope_fly_core)

# The window: GLFW + OpenGL 3.3 + Dear ImGui. Only this target links them. Debian's
# libimgui-dev ships libimgui.so and, as example sources, the GLFW and OpenGL3 backends; those
# may be gzip-compressed (Debian compresses large files under /usr/share/doc), so a .gz is
# unpacked into the build folder. Without the packages leapscope builds without the window and
# `leapscope fly` says so.
pkg_check_modules(GLFW IMPORTED_TARGET glfw3)
pkg_check_modules(IMGUI IMPORTED_TARGET imgui)
find_package(OpenGL COMPONENTS OpenGL)
set(LEAPSCOPE_IMGUI_BACKENDS_DIR "/usr/share/doc/libimgui-dev/examples/backends"
    CACHE PATH "Folder with imgui_impl_glfw.cpp and imgui_impl_opengl3.cpp (or .cpp.gz)")
find_path(LEAPSCOPE_IMGUI_BACKEND_INCLUDE imgui_impl_glfw.h
          PATHS /usr/include/imgui/backends ${LEAPSCOPE_IMGUI_BACKENDS_DIR} NO_DEFAULT_PATH)
set(backend_sources "")
foreach(backend imgui_impl_glfw imgui_impl_opengl3)
  set(src "${LEAPSCOPE_IMGUI_BACKENDS_DIR}/${backend}.cpp")
  set(unpacked "${CMAKE_CURRENT_BINARY_DIR}/imgui_backends/${backend}.cpp")
  if(EXISTS "${src}")
    list(APPEND backend_sources "${src}")
  elseif(EXISTS "${src}.gz")
    file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/imgui_backends")
    execute_process(COMMAND gzip -dc "${src}.gz" OUTPUT_FILE "${unpacked}" RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "cannot unpack ${src}.gz")
    endif()
    list(APPEND backend_sources "${unpacked}")
  endif()
endforeach()
list(LENGTH backend_sources backend_count)

if(GLFW_FOUND AND IMGUI_FOUND AND OpenGL_OpenGL_FOUND AND LEAPSCOPE_IMGUI_BACKEND_INCLUDE
   AND backend_count EQUAL 2)
  add_library(leapscope_imgui_backends STATIC ${backend_sources})
  target_include_directories(leapscope_imgui_backends PUBLIC ${LEAPSCOPE_IMGUI_BACKEND_INCLUDE})
  target_link_libraries(leapscope_imgui_backends PUBLIC PkgConfig::IMGUI PkgConfig::GLFW OpenGL::OpenGL
                        ${CMAKE_DL_LIBS})

  add_library(leapscope_fly STATIC fly/coverage_panel.cpp fly/findings_panel.cpp fly/fly_app.cpp
            fly/overlay.cpp fly/slice_panel.cpp)
  target_link_libraries(leapscope_fly PUBLIC leapscope_fly_core leapscope_imgui_backends
                        PRIVATE PkgConfig::OIIO)
  target_link_libraries(leapscope PRIVATE leapscope_fly)
  target_compile_definitions(leapscope PRIVATE LEAPSCOPE_HAVE_FLY=1)
  set(LEAPSCOPE_HAVE_FLY ON PARENT_SCOPE)
else()
  message(WARNING "GLFW, Dear ImGui (with its backends) or OpenGL not found: building leapscope "
                  "without the fly-through window (scripts/install-deps.sh installs them)")
endif()
