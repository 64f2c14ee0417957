# tests: GoogleTest unit tests (one tests/<unit>_test.cpp per unit), integration tests of the
# process graph and convergence tests. Each area lists its tests in its own tests/<area>.cmake
# (core_polynomial.cmake, rig_sim.cmake, ...), with rigloop_add_unit_test().
find_package(GTest REQUIRED)
include(GoogleTest)

# The headers nearly every test source includes, parsed once per build instead of once per source:
# this target makes the precompiled header, and every test program (rigloop_add_unit_test) and the
# support library reuse it (REUSE_FROM), so they are compiled with the same options
# (rigloop_test_options). 1.4-3.8 CPU s a source, measured in docs/performance.md, "Build";
# -DCMAKE_DISABLE_PRECOMPILE_HEADERS=ON builds without it.
add_library(rigloop_test_pch OBJECT support/precompiled.cpp)
target_link_libraries(rigloop_test_pch PRIVATE Eigen3::Eigen GTest::gtest)
# <core/eigen_instances.hpp>: the Eigen members core compiles once (core/CMakeLists.txt) are not
# compiled again in a test source at -Og, so the library's calls to them do not end up linked to a
# test's slower copy.
rigloop_include_root(core core_root)
target_include_directories(rigloop_test_pch PRIVATE ${core_root})
target_precompile_headers(rigloop_test_pch PRIVATE
  <gtest/gtest.h> <Eigen/Core> <core/eigen_instances.hpp>
  <algorithm> <cmath> <filesystem> <fstream> <memory> <random> <sstream> <stdexcept> <string>
  <vector>)
rigloop_test_options(rigloop_test_pch)

add_library(rigloop_test_support STATIC support/eigen_compare.cpp support/process.cpp support/test_paths.cpp)
# "tests/..." only: a test sees the libraries' headers through the libraries it links (DEPS).
rigloop_include_root(tests tests_root)
target_include_directories(rigloop_test_support PUBLIC ${tests_root})
target_link_libraries(rigloop_test_support PUBLIC Eigen3::Eigen GTest::gtest)
target_compile_definitions(rigloop_test_support PRIVATE
  RIGLOOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RIGLOOP_BINARY_DIR="${PROJECT_BINARY_DIR}")
rigloop_test_options(rigloop_test_support)
target_precompile_headers(rigloop_test_support REUSE_FROM rigloop_test_pch)

# The run's own DDS partition (support/test_partition.cpp), in every test program: an object
# library's objects are always linked, whether or not the program references them.
add_library(rigloop_test_partition OBJECT support/test_partition.cpp)
rigloop_target_options(rigloop_test_partition)

file(GLOB area_lists CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
list(SORT area_lists)
foreach(area_list IN LISTS area_lists)
  include(${area_list})
endforeach()
# The test programs several area lists' tests share (rigloop_add_unit_test(... PROGRAM P)).
rigloop_add_test_programs()

# The tests labelled `unit` (see rigloop_add_unit_test), as one build target.
get_property(unit_test_targets GLOBAL PROPERTY RIGLOOP_UNIT_TEST_TARGETS)
add_custom_target(unit_tests)
add_dependencies(unit_tests ${unit_test_targets})
