cmake_minimum_required(VERSION 3.10)
project(mono_msckf)

# Release by default: the filter is meant to run fast; no -march=native unless asked
# (MONO_MSCKF_NATIVE), so a binary built here runs on any x86-64 robot computer.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# For a build on the computer that runs it: Eigen then uses AVX2/FMA where the CPU has them
# (measured on the renders: back-end time 0.55-0.65x the portable build's, the same trajectory).
option(MONO_MSCKF_NATIVE "Optimize for the building machine's CPU (-march=native)" OFF)
if(MONO_MSCKF_NATIVE)
  add_compile_options(-march=native)
endif()
# GCC 12 reports false positives inside Eigen 3.4 expression templates.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12)
  add_compile_options(-Wno-maybe-uninitialized)
endif()

# MONO_MSCKF_CORE_ONLY builds the ROS-free core, its tests and benchmarks with
# plain CMake (no catkin, no ROS): the fast loop for algorithm work.
option(MONO_MSCKF_CORE_ONLY "Build only the ROS-free core, tests and benchmarks" OFF)
option(MONO_MSCKF_TSAN "Build with ThreadSanitizer" OFF)
# The TSan build (scripts/test.sh --sanitize thread) leaves them out: the core's gtests are
# single-threaded, TSan has nothing to watch there; the rostests drive the threads.
option(MONO_MSCKF_BUILD_TESTS "Build the gtests and benchmarks" ON)
option(MONO_MSCKF_ASAN "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(MONO_MSCKF_TSAN AND MONO_MSCKF_ASAN)
  message(FATAL_ERROR "MONO_MSCKF_TSAN and MONO_MSCKF_ASAN cannot be combined")
endif()
# Sanitizer builds compile at -O1 with line tables only (-g1), after the build type's -O3 so they win:
# ASan + UBSan at -O3 -g took 6.8x a normal compile of the filter's update.cpp, at -O1 -g1 2.3x, and
# line tables are all a sanitizer report needs for file:line stacks.
if(MONO_MSCKF_TSAN)
  add_compile_options(-fsanitize=thread -O1 -g1)
  add_link_options(-fsanitize=thread)
endif()
if(MONO_MSCKF_ASAN)
  # UBSan findings abort when UBSAN_OPTIONS has halt_on_error=1 (scripts/test.sh --sanitize address sets it).
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -O1 -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc features2d video calib3d imgcodecs)
# Boost.Math (chi-square quantiles of the gate): header-only.
find_package(Boost REQUIRED)
# yaml-cpp (calibration files, the offline config). Its config sets YAML_CPP_LIBRARIES and
# YAML_CPP_INCLUDE_DIR on Ubuntu 20.04 (0.6) and Debian 12 (0.7) alike; the target names differ.
find_package(yaml-cpp REQUIRED)

# SuiteSparse ships no CMake config on Debian 12 / Ubuntu 20.04: find SPQR by hand.
find_path(SPQR_INCLUDE_DIR SuiteSparseQR.hpp PATH_SUFFIXES suitesparse)
find_library(SPQR_LIBRARY spqr)
find_library(CHOLMOD_LIBRARY cholmod)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig)
if(NOT SPQR_INCLUDE_DIR OR NOT SPQR_LIBRARY OR NOT CHOLMOD_LIBRARY)
  message(FATAL_ERROR "SuiteSparse (SPQR, CHOLMOD) not found: run scripts/setup.sh (apt: libsuitesparse-dev)")
endif()
set(SUITESPARSE_LIBRARIES ${SPQR_LIBRARY} ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})

if(NOT MONO_MSCKF_CORE_ONLY)
  find_package(catkin REQUIRED COMPONENTS
    roscpp nodelet pluginlib std_msgs sensor_msgs nav_msgs geometry_msgs
    diagnostic_msgs diagnostic_updater std_srvs tf2 tf2_ros cv_bridge
    image_transport rosbag message_generation)
  file(GLOB MSG_FILES RELATIVE ${PROJECT_SOURCE_DIR}/msg ${PROJECT_SOURCE_DIR}/msg/*.msg)
  if(MSG_FILES)
    add_message_files(DIRECTORY msg FILES ${MSG_FILES})
    generate_messages(DEPENDENCIES std_msgs)
  endif()
  catkin_package(
    INCLUDE_DIRS include
    LIBRARIES mono_msckf_core
    CATKIN_DEPENDS roscpp nodelet std_msgs sensor_msgs nav_msgs message_runtime)
  set(MONO_MSCKF_BIN_DIR ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
else()
  set(MONO_MSCKF_BIN_DIR ${CMAKE_BINARY_DIR}/bin)
endif()

# ---------------------------------------------------------------------------
# Core library: every algorithm, no ROS. One concept per file; the glob lets
# each component add files without touching this list.
file(GLOB_RECURSE CORE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/core/*.cpp)
add_library(mono_msckf_core ${CORE_SOURCES})
target_include_directories(mono_msckf_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_include_directories(mono_msckf_core SYSTEM PUBLIC
  ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS} ${SPQR_INCLUDE_DIR} ${Boost_INCLUDE_DIRS} ${YAML_CPP_INCLUDE_DIR})
target_link_libraries(mono_msckf_core PUBLIC ${OpenCV_LIBS} ${SUITESPARSE_LIBRARIES} ${YAML_CPP_LIBRARIES})

# The EKF correction kernels again, built with AVX2 + FMA (filter/update.h: chosen at run time on
# CPUs that have them; about half the back-end's time on the renders). Its own shared library with
# hidden symbols: its Eigen code never mixes with the core's SSE2 instantiations, and a CPU without
# AVX2 loads it but never calls into it.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2 -mfma" MONO_MSCKF_CXX_HAS_AVX2)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND MONO_MSCKF_CXX_HAS_AVX2 AND NOT MONO_MSCKF_NATIVE)
  add_library(mono_msckf_kernels_avx2 SHARED ${PROJECT_SOURCE_DIR}/src/core/filter/correction_kernel.cpp)
  target_include_directories(mono_msckf_kernels_avx2 PRIVATE ${PROJECT_SOURCE_DIR}/include)
  target_include_directories(mono_msckf_kernels_avx2 SYSTEM PRIVATE ${EIGEN3_INCLUDE_DIR})
  target_compile_definitions(mono_msckf_kernels_avx2 PRIVATE
    MONO_MSCKF_KERNEL_NS=kernels_avx2 MONO_MSCKF_KERNEL_EXPORT EIGEN_MAX_ALIGN_BYTES=16)
  target_compile_options(mono_msckf_kernels_avx2 PRIVATE -mavx2 -mfma -fvisibility=hidden -fvisibility-inlines-hidden)
  target_link_libraries(mono_msckf_core PRIVATE mono_msckf_kernels_avx2)
  target_compile_definitions(mono_msckf_core PRIVATE MONO_MSCKF_HAVE_AVX2_KERNELS)
  set(MONO_MSCKF_KERNEL_LIBRARIES mono_msckf_kernels_avx2)
endif()

# ---------------------------------------------------------------------------
# The simulator's renderer (scripts/mono_msckf_tools/render.py calls it through ctypes): its one
# implementation, built here rather than by a compiler at run time. Test-data tooling, not part of
# the filter: built for this CPU with OpenMP, as every render in the README was made. Not in the
# sanitizer builds (Python loads the normal build's).
if(NOT MONO_MSCKF_ASAN AND NOT MONO_MSCKF_TSAN)
  add_library(mono_msckf_render_kernel SHARED ${PROJECT_SOURCE_DIR}/src/sim/render_kernel.cpp)
  target_compile_options(mono_msckf_render_kernel PRIVATE -O3 -fno-math-errno -march=native)
  find_package(OpenMP)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(mono_msckf_render_kernel PRIVATE OpenMP::OpenMP_CXX)
  endif()
endif()

# ---------------------------------------------------------------------------
# Tests (gtest) and benchmarks on the core. test/support holds shared test
# utilities (analytic trajectories, the feature-level simulator).
enable_testing()
find_package(Threads REQUIRED)
if(MONO_MSCKF_BUILD_TESTS)
find_package(GTest REQUIRED)
file(GLOB_RECURSE TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/support/*.cpp)
list(FILTER TEST_SUPPORT_SOURCES EXCLUDE REGEX "/gtest_main\\.cpp$")
add_library(mono_msckf_test_support STATIC ${TEST_SUPPORT_SOURCES} ${PROJECT_SOURCE_DIR}/test/support/empty.cpp)
target_include_directories(mono_msckf_test_support PUBLIC ${PROJECT_SOURCE_DIR}/test)
target_link_libraries(mono_msckf_test_support PUBLIC mono_msckf_core)
target_compile_definitions(mono_msckf_test_support PUBLIC
  MONO_MSCKF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MONO_MSCKF_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(mono_msckf_test_support PUBLIC GTest::GTest)
# main() of the core tests: prints a marker when tests were skipped and none failed (see the file).
add_library(mono_msckf_gtest_main STATIC ${PROJECT_SOURCE_DIR}/test/support/gtest_main.cpp)
target_link_libraries(mono_msckf_gtest_main PUBLIC GTest::GTest)

file(GLOB CORE_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/core/test_*.cpp)
foreach(test_src ${CORE_TESTS})
  get_filename_component(test_name ${test_src} NAME_WE)
  add_executable(${test_name} ${test_src})
  target_link_libraries(${test_name} mono_msckf_test_support mono_msckf_gtest_main GTest::GTest Threads::Threads)
  set_target_properties(${test_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  add_test(NAME ${test_name} COMMAND ${test_name})
  # A binary whose tests skipped (shared data missing outside CI) and none failed counts as skipped.
  # Not gtest's "[  SKIPPED ]": ctest lets a skip expression override a failing exit code.
  set_tests_properties(${test_name} PROPERTIES SKIP_REGULAR_EXPRESSION "MONO_MSCKF_SKIPPED_NO_FAILURE")
endforeach()

file(GLOB BENCHES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/bench_*.cpp)
foreach(bench_src ${BENCHES})
  get_filename_component(bench_name ${bench_src} NAME_WE)
  add_executable(${bench_name} ${bench_src})
  target_link_libraries(${bench_name} mono_msckf_test_support)
  set_target_properties(${bench_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()
endif()  # MONO_MSCKF_BUILD_TESTS

# ---------------------------------------------------------------------------
# ROS adapters (nodelets, offline runner): see src/ros/CMakeLists.txt.
if(NOT MONO_MSCKF_CORE_ONLY AND EXISTS ${PROJECT_SOURCE_DIR}/src/ros/CMakeLists.txt)
  include(${PROJECT_SOURCE_DIR}/src/ros/CMakeLists.txt)
endif()
