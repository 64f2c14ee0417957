# rigloop: off-line drive-file correction for servo-hydraulic test rigs.
cmake_minimum_required(VERSION 3.25)
project(rigloop VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RIGLOOP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RIGLOOP_BUILD_BENCHMARKS "Build the Google Benchmark programs in bench/" ON)
option(RIGLOOP_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang; ASan + UBSan)" OFF)
include(CTest)  # defines BUILD_TESTING

# ccache unless a launcher is given (-DCMAKE_CXX_COMPILER_LAUNCHER=...).
find_program(RIGLOOP_CCACHE ccache)
if(RIGLOOP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${RIGLOOP_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RigloopHelpers)
if(RIGLOOP_BUILD_FUZZERS)
  include(RigloopFuzzing)  # instruments every target below, generated code included
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvode)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL 3 REQUIRED)  # libssl-dev: the lab credentials (services/security)

# Dependencies run one way: core <- rig_sim, correction <- services <- rigloop.
add_subdirectory(core)
add_subdirectory(rig_sim)
add_subdirectory(correction)
add_subdirectory(idl)
add_subdirectory(services)

if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(RIGLOOP_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(RIGLOOP_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: bench/ is skipped")
  endif()
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/examples/CMakeLists.txt)
  add_subdirectory(examples)
endif()
