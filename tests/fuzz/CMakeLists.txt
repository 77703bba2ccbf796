# Fuzz targets for every reader of a file a user hands leapscope (fuzz_target.h says what each
# checks). In the normal build each target is linked with replay_main.cpp, and CTest runs it over
# its kept inputs, corpus/TARGET/ (the seeds, and every input that once found a bug). With
# LEAPSCOPE_FUZZ (clang; scripts/fuzz.sh), each is a libFuzzer binary and the libraries are
# instrumented for it.
set(fuzz_targets nrrd metaimage nifti dicom scene recorded_path centerline colon_truth findings)
# The window's layout file goes through Dear ImGui's own parser, where the window is built.
pkg_check_modules(FUZZ_IMGUI IMPORTED_TARGET imgui)
if(FUZZ_IMGUI_FOUND)
  list(APPEND fuzz_targets imgui_ini)
endif()

add_library(leapscope_fuzz_target STATIC fuzz_target.cpp)
target_link_libraries(leapscope_fuzz_target PUBLIC leapscope_renderer)

foreach(t ${fuzz_targets})
  if(LEAPSCOPE_FUZZ)
    add_executable(fuzz_${t} ${t}_fuzz.cpp)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${t} ${t}_fuzz.cpp replay_main.cpp)
    add_test(NAME fuzz_replay_${t} COMMAND fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  endif()
  target_link_libraries(fuzz_${t} PRIVATE leapscope_fuzz_target leapscope_app_core
                        leapscope_navigation leapscope_datasets ZLIB::ZLIB nlohmann_json::nlohmann_json)
endforeach()
if(FUZZ_IMGUI_FOUND)
  target_link_libraries(fuzz_imgui_ini PRIVATE PkgConfig::FUZZ_IMGUI)
endif()
list(TRANSFORM fuzz_targets PREPEND fuzz_ OUTPUT_VARIABLE fuzz_binaries)
add_custom_target(leapscope_fuzz_targets DEPENDS ${fuzz_binaries})

# Remakes the seeds (make_corpus.cpp); not part of any test.
if(NOT LEAPSCOPE_FUZZ)
  add_executable(leapscope_fuzz_make_corpus make_corpus.cpp ../dicom_writer.cpp)
  target_compile_definitions(leapscope_fuzz_make_corpus PRIVATE
    LEAPSCOPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(leapscope_fuzz_make_corpus PRIVATE leapscope_app_core leapscope_navigation
                        leapscope_datasets leapscope_gdcm)
endif()
