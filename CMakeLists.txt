cmake_minimum_required(VERSION 3.22)
project(leapscope VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LEAPSCOPE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LEAPSCOPE_BUILD_TESTS "Build the GoogleTest suite" ON)
# Fuzzing (scripts/fuzz.sh; clang only): every library instrumented for libFuzzer, with ASan and
# UBSan, and the fuzz targets of tests/fuzz/ built as libFuzzer binaries instead of the tests.
option(LEAPSCOPE_FUZZ "Build the libFuzzer targets (clang) instead of the tests" OFF)
# ThreadSanitizer (scripts/tsan.sh): every library of ours instrumented, TBB too (built from
# Debian's source with TBB_SANITIZE=thread: found through TBB_DIR), and only the tests of the
# code that runs threads built (tests/CMakeLists.txt).
option(LEAPSCOPE_TSAN "Build with ThreadSanitizer (the threaded part of the tests only)" OFF)
option(LEAPSCOPE_NATIVE "Compile for the building machine's CPU (-march=native; 8-lane ray packets with AVX2)" ON)

# Warnings and floating-point rules for every target of ours, as one INTERFACE target.
# -ffp-contract=off: a leaped ray and a plain ray must compute every sample position with the
# same roundings; letting the compiler fuse a*b+c in one inlined copy and not in another would
# break bit-exact verification.
add_library(leapscope_options INTERFACE)
target_compile_options(leapscope_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter -ffp-contract=off)
# -march=native: the ray-packet width follows the instruction set (renderer/detail/simd.h), and AVX2
# doubles it. Images do not depend on it (every lane does the scalar arithmetic); the binary
# then runs only on CPUs like the one that built it, so turn it off for builds to ship.
if(LEAPSCOPE_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native LEAPSCOPE_HAS_MARCH_NATIVE)
  if(LEAPSCOPE_HAS_MARCH_NATIVE)
    target_compile_options(leapscope_options INTERFACE -march=native)
  endif()
endif()
if(LEAPSCOPE_SANITIZE)
  target_compile_options(leapscope_options INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(leapscope_options INTERFACE -fsanitize=address,undefined)
endif()
if(LEAPSCOPE_TSAN)
  target_compile_options(leapscope_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(leapscope_options INTERFACE -fsanitize=thread)
endif()
if(LEAPSCOPE_FUZZ)
  target_compile_options(leapscope_options INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(leapscope_options INTERFACE -fsanitize=address,undefined)
endif()
target_include_directories(leapscope_options INTERFACE ${PROJECT_SOURCE_DIR})

find_package(glm REQUIRED)
find_package(TBB REQUIRED)
# Debian 12's OpenImageIO CMake config names /usr/include/opencv4 even when OpenCV is not
# installed, which fails the generate step; its pkg-config file is correct, so use that.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# FFmpeg's libraries for movies (app/movie_writer.h): H.264 through libavcodec's libx264, the
# MP4 muxer, the RGB to yuv420p conversion.
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavcodec libavformat libswscale libavutil)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
# GDCM (DICOM) and NIfTI: Debian 12's CMake package files of both name files their -dev packages
# do not install (GDCM's command-line tools; NIfTI's libraries under /usr/lib instead of the
# multiarch folder), so the headers and libraries are found directly.
find_path(GDCM_INCLUDE_DIR gdcmImageReader.h PATH_SUFFIXES gdcm-3.0 REQUIRED)
find_library(GDCM_MSFF_LIBRARY gdcmMSFF REQUIRED)
find_library(GDCM_DSED_LIBRARY gdcmDSED REQUIRED)
find_library(GDCM_DICT_LIBRARY gdcmDICT REQUIRED)
find_library(GDCM_COMMON_LIBRARY gdcmCommon REQUIRED)
add_library(leapscope_gdcm INTERFACE)
target_include_directories(leapscope_gdcm SYSTEM INTERFACE ${GDCM_INCLUDE_DIR})
target_link_libraries(leapscope_gdcm INTERFACE ${GDCM_MSFF_LIBRARY} ${GDCM_DSED_LIBRARY}
  ${GDCM_DICT_LIBRARY} ${GDCM_COMMON_LIBRARY})
find_path(NIFTI_INCLUDE_DIR nifti2_io.h PATH_SUFFIXES nifti REQUIRED)
find_library(NIFTI2_LIBRARY nifti2 REQUIRED)
find_library(ZNZ_LIBRARY znz REQUIRED)
add_library(leapscope_nifti INTERFACE)
target_include_directories(leapscope_nifti SYSTEM INTERFACE ${NIFTI_INCLUDE_DIR})
target_link_libraries(leapscope_nifti INTERFACE ${NIFTI2_LIBRARY} ${ZNZ_LIBRARY} ZLIB::ZLIB m)

add_subdirectory(renderer)
add_subdirectory(datasets)
add_subdirectory(navigation)
add_subdirectory(app)

if(LEAPSCOPE_FUZZ)
  add_subdirectory(tests/fuzz)
elseif(LEAPSCOPE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
