# SPDX-License-Identifier: BSD-3-Clause
cmake_minimum_required(VERSION 3.16)
# C must be enabled: Debian's VTK config (pulled in by PCL) probes VTK::mpi with C.
project(spherecal VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SPHERECAL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SPHERECAL_BUILD_BENCH "Build the benchmarks" ON)
option(SPHERECAL_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SPHERECAL_FUZZ "Build the libFuzzer targets of fuzz/ (clang; implies ASan + UBSan)" OFF)
set(SPHERECAL_FUZZ_SECONDS 10 CACHE STRING "How long each fuzz target runs as a ctest test")
# The Python module (python/, `import spherecal`): on when Python 3's development files and
# pybind11 are found (Debian: python3-dev, pybind11-dev); OFF skips it.
# The library's rooms as unity builds (several .cpp per compiler run, the PCL headers parsed
# once per batch): README command 1 (scripts/build --cli) and the sanitizer/fuzz build use it;
# the default build keeps one file per run, so a missing include still fails somewhere.
option(SPHERECAL_UNITY "Build the library's rooms as unity builds" OFF)
# The test executables as unity builds (up to 16 test files per compiler run: GoogleTest, Eigen
# and PCL headers parsed once per batch instead of once per file, which is most of a test
# file's compile time; 16 against 8 took the four largest test executables from 164 to 135 s
# of CPU, 2026-12-24). scripts/build turns it on for the full build, so CI and developers share it.
option(SPHERECAL_UNITY_TESTS "Build the test executables as unity builds" OFF)
set(SPHERECAL_UNITY_TESTS_BATCH 16 CACHE STRING "Test files per compiler run when SPHERECAL_UNITY_TESTS is on")
option(SPHERECAL_PYTHON "Build the Python module (pybind11) when Python 3 and pybind11 are found" ON)

if(SPHERECAL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan, Eigen stops trusting glibc's 16-byte-aligned malloc and switches to its
  # handmade aligned allocator: memory PCL's (uninstrumented) libraries allocate and our code
  # frees then mismatches (heap-buffer-overflow in handmade_aligned_free). Keep the choice
  # Debian's PCL was built with.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(SPHERECAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SPHERECAL_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)  # as for SPHERECAL_SANITIZE
endif()
# No -march=native: Debian's PCL is built without SIMD flags and a mismatch crashes
# in Eigen's aligned_free (PCL #5806).
add_compile_options(-Wall -Wextra)
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # clang names every `#pragma omp simd` loop it did not vectorize (-Wpass-failed); at the
  # sanitizer and fuzz builds' -O1 that is each of them, every build: noise, not a finding.
  add_compile_options(-Wno-pass-failed)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
set(_spherecal_pcl_components common io sample_consensus segmentation filters registration)
# README command 1 builds the executable from PCL's headers alone when libpcl-dev is not
# installed (cmake/PCLHeaders.cmake); this option takes that path even when it is (its test).
option(SPHERECAL_PCL_FROM_HEADERS "Use PCL's headers and libpcl_common alone, even with libpcl-dev installed" OFF)
if(NOT SPHERECAL_PCL_FROM_HEADERS)
  find_package(PCL 1.10 QUIET COMPONENTS ${_spherecal_pcl_components})
endif()
if(SPHERECAL_PCL_FROM_HEADERS OR (NOT PCL_FOUND AND NOT PCL_DIR))
  # No libpcl-dev at all: PCL's headers alone, for the executable (README command 1).
  include(cmake/PCLHeaders.cmake)
elseif(NOT PCL_FOUND)
  find_package(PCL 1.10 REQUIRED COMPONENTS ${_spherecal_pcl_components})  # says why
endif()
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

add_subdirectory(lib)
add_subdirectory(filters)
add_subdirectory(tools)

if(SPHERECAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPHERECAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SPHERECAL_PYTHON AND NOT SPHERECAL_FUZZ AND NOT SPHERECAL_SANITIZE
   AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python)
endif()
if(SPHERECAL_FUZZ)
  enable_testing()
  add_subdirectory(fuzz)
endif()

# --- install + export: find_package(spherecal) gives spherecal::spherecal, spherecal::filters
# (not with PCL's headers alone: an embedder needs libpcl-dev's CMake package, which the
# installed spherecalConfig.cmake finds)
if(NOT SPHERECAL_PCL_HEADERS_ONLY)
  install(EXPORT spherecalTargets NAMESPACE spherecal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spherecal)
  configure_package_config_file(cmake/spherecalConfig.cmake.in
    ${CMAKE_BINARY_DIR}/spherecalConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spherecal)
  write_basic_package_version_file(${CMAKE_BINARY_DIR}/spherecalConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_BINARY_DIR}/spherecalConfig.cmake ${CMAKE_BINARY_DIR}/spherecalConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spherecal)
endif()
