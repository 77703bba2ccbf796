find_package(GTest REQUIRED)

# The rule the headless screenshot test applies (tests/fly/screenshot_check.h): used by the
# checker below and unit-tested in the test binary.
add_library(leapscope_shot_rule STATIC fly/screenshot_check.cpp)
target_link_libraries(leapscope_shot_rule PUBLIC leapscope_options)

# ThreadSanitizer (scripts/tsan.sh): only the tests of what runs threads (the renderer's tiles,
# the colon generator, the distance field and the lumen, coverage, the window's render worker),
# in a binary of their own; none of the rest below.
if(LEAPSCOPE_TSAN)
  file(GLOB thread_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/renderer_*_test.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/navigation_*_test.cpp)
  add_executable(leapscope_thread_tests ${thread_test_sources} datasets_colon_test.cpp
                 app_fly_test.cpp)
  target_link_libraries(leapscope_thread_tests PRIVATE leapscope_fly_core leapscope_app_core
    leapscope_navigation leapscope_datasets leapscope_renderer leapscope_renderer_test_seams
    leapscope_shot_rule nlohmann_json::nlohmann_json PkgConfig::OIIO GTest::gtest_main)
  target_compile_definitions(leapscope_thread_tests PRIVATE
    LEAPSCOPE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  include(GoogleTest)
  gtest_discover_tests(leapscope_thread_tests DISCOVERY_TIMEOUT 120)
  return()
endif()

# Every tests/<module>_<topic>_test.cpp is part of the one test binary.
file(GLOB LEAPSCOPE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(leapscope_tests ${LEAPSCOPE_TEST_SOURCES} dicom_writer.cpp movie_decoder.cpp)
target_link_libraries(leapscope_tests PRIVATE leapscope_app_core leapscope_navigation leapscope_datasets
  leapscope_renderer leapscope_renderer_test_seams
  nlohmann_json::nlohmann_json PkgConfig::OIIO PkgConfig::LIBAV leapscope_gdcm GTest::gtest_main)
target_compile_definitions(leapscope_tests PRIVATE
  LEAPSCOPE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
include(GoogleTest)
gtest_discover_tests(leapscope_tests DISCOVERY_TIMEOUT 120)

# The fly-through window (app/fly/): its window-free parts are in the test binary; the window
# itself is checked headless, under Xvfb, by tests/fly/fly_headless_test.sh with the checker.
target_link_libraries(leapscope_tests PRIVATE leapscope_fly_core leapscope_shot_rule)
add_executable(leapscope_shot_check fly/shot_check_main.cpp)
target_link_libraries(leapscope_shot_check PRIVATE leapscope_shot_rule PkgConfig::OIIO)
# Decodes a movie and counts its frames (the `fly --movie` test below).
add_executable(leapscope_movie_check fly/movie_check_main.cpp movie_decoder.cpp)
target_include_directories(leapscope_movie_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(leapscope_movie_check PRIVATE leapscope_options PkgConfig::LIBAV)
if(LEAPSCOPE_HAVE_FLY)
  set(fly_test_script ${CMAKE_CURRENT_SOURCE_DIR}/fly/fly_headless_test.sh)
  set(fly_test_dir ${CMAKE_CURRENT_BINARY_DIR}/fly)
  add_test(NAME fly_screenshot_headless
           COMMAND sh ${fly_test_script} shot $<TARGET_FILE:leapscope>
                   $<TARGET_FILE:leapscope_shot_check> ${fly_test_dir} fly-shot)
  add_test(NAME fly_verify_headless
           COMMAND sh ${fly_test_script} shot $<TARGET_FILE:leapscope>
                   $<TARGET_FILE:leapscope_shot_check> ${fly_test_dir} fly-verify-shot --verify)
  add_test(NAME fly_slices_click_headless
           COMMAND sh ${fly_test_script} click $<TARGET_FILE:leapscope>
                   $<TARGET_FILE:leapscope_shot_check> ${fly_test_dir} fly-slices-shot)
  add_test(NAME fly_coverage_headless
           COMMAND sh ${fly_test_script} coverage $<TARGET_FILE:leapscope> ${fly_test_dir})
  add_test(NAME fly_findings_headless
           COMMAND sh ${fly_test_script} findings $<TARGET_FILE:leapscope> ${fly_test_dir})
  add_test(NAME fly_movie_headless
           COMMAND sh ${fly_test_script} movie $<TARGET_FILE:leapscope>
                   $<TARGET_FILE:leapscope_movie_check> ${fly_test_dir})
  add_test(NAME fly_without_display COMMAND sh ${fly_test_script} nodisplay $<TARGET_FILE:leapscope>)
  # The first of them generates the colon into the build's cache: minutes in a sanitizer build.
  set_tests_properties(fly_screenshot_headless fly_verify_headless fly_slices_click_headless
                       fly_coverage_headless fly_findings_headless fly_movie_headless PROPERTIES
                       TIMEOUT 400 SKIP_RETURN_CODE 77 RESOURCE_LOCK leapscope_colon_cache)
  set_tests_properties(fly_without_display PROPERTIES TIMEOUT 30)
  # The soaks' CI versions (app/soak.h): 1,000 frames of the built-in colon in the window and in
  # bench, every 100th verified, coverage marked, memory after warm-up within 1%. The README's
  # 10,000-frame runs are the same commands with more frames at the default sizes. Not under the
  # sanitizers (label soak): their allocators keep freed memory in quarantine.
  add_test(NAME soak_window
           COMMAND sh ${fly_test_script} soak $<TARGET_FILE:leapscope> ${fly_test_dir} 1000
                   --size 640x400)
  add_test(NAME soak_bench
           COMMAND $<TARGET_FILE:leapscope> bench --soak 1000 --size 256x256 --coverage
                   --json ${fly_test_dir}/soak-bench.json --plot ${fly_test_dir}/soak-bench.png)
  set_tests_properties(soak_bench PROPERTIES
                       ENVIRONMENT LEAPSCOPE_CACHE_DIR=${fly_test_dir}/cache
                       FAIL_REGULAR_EXPRESSION "resident memory: [^\n]*bound 1%: OUTSIDE")
  set_tests_properties(soak_window soak_bench PROPERTIES
                       TIMEOUT 900 SKIP_RETURN_CODE 77 LABELS soak
                       RESOURCE_LOCK leapscope_colon_cache)
endif()

# The process tests/util_save_kill_test.cpp kills while it saves (tests/save_loop_main.cpp).
add_executable(leapscope_save_loop save_loop_main.cpp)
target_link_libraries(leapscope_save_loop PRIVATE leapscope_app_core leapscope_navigation
                      leapscope_datasets leapscope_renderer)
add_dependencies(leapscope_tests leapscope_save_loop)
target_compile_definitions(leapscope_tests PRIVATE
  LEAPSCOPE_SAVE_LOOP="$<TARGET_FILE:leapscope_save_loop>")

# The fuzz targets' kept inputs, replayed (tests/fuzz/CMakeLists.txt).
add_subdirectory(fuzz)

# Loading time of a 512 x 512 x 500 DICOM series (a benchmark run by hand, not by CTest).
add_executable(leapscope_dicom_bench bench/dicom_load_bench.cpp dicom_writer.cpp)
target_link_libraries(leapscope_dicom_bench PRIVATE leapscope_datasets leapscope_gdcm TBB::tbb)

# Reslice time of axial, coronal, sagittal and oblique slices of the colon and a CT-sized volume
# at 512 x 512 and 256 x 256 (a benchmark run by hand, not by CTest; it checks its slices first).
add_executable(leapscope_reslice_bench bench/reslice_bench.cpp)
target_link_libraries(leapscope_reslice_bench PRIVATE leapscope_datasets leapscope_renderer TBB::tbb)

# The peer benchmark against VTK's vtkFixedPointVolumeRayCastMapper (scripts/peer-bench.sh),
# built when VTK 9 is installed (Debian: libvtk9-dev) and not in the sanitizer builds. Its CTest
# renders two small views of the colon and of Neghip (unshaded) under Xvfb and checks that both
# renderers show the same picture and that leaping stayed exact; the README's figures are the
# script's full run.
if(NOT LEAPSCOPE_SANITIZE AND NOT LEAPSCOPE_TSAN)
  enable_language(C)  # VTK's CMake package looks for MPI and HDF5 with the C compiler
  find_package(VTK 9 QUIET COMPONENTS CommonCore CommonDataModel RenderingCore RenderingOpenGL2
               RenderingVolume RenderingVolumeOpenGL2 InteractionStyle)
  if(VTK_FOUND)
    message(STATUS "VTK ${VTK_VERSION}: building the peer benchmark (leapscope_vtk_peer_bench)")
    add_executable(leapscope_vtk_peer_bench bench/vtk_peer_bench.cpp)
    target_link_libraries(leapscope_vtk_peer_bench PRIVATE leapscope_app_core ${VTK_LIBRARIES})
    vtk_module_autoinit(TARGETS leapscope_vtk_peer_bench MODULES ${VTK_LIBRARIES})
    add_test(NAME peer_bench_vtk
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/bench/peer_bench_test.sh
                     $<TARGET_FILE:leapscope_vtk_peer_bench> ${CMAKE_CURRENT_BINARY_DIR}/peer
                     ${CMAKE_CURRENT_BINARY_DIR}/fly/cache ${PROJECT_SOURCE_DIR}/datasets/scenes)
    set_tests_properties(peer_bench_vtk PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
                         RESOURCE_LOCK leapscope_colon_cache)
  else()
    message(STATUS "VTK 9 not found: no peer benchmark (scripts/peer-bench.sh installs it)")
  endif()
endif()
