# Shared CMake helpers: warnings, sanitizers, libraries and unit tests.

set(RIGLOOP_WARNINGS -Wall -Wextra -Wpedantic)

# rigloop_target_options(TARGET): the project's warnings and optional sanitizers.
function(rigloop_target_options target)
  target_compile_options(${target} PRIVATE ${RIGLOOP_WARNINGS})
  if(RIGLOOP_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# rigloop_test_options(TARGET): rigloop_target_options plus what test code is compiled with. The
# precompiled header of the tests (tests/CMakeLists.txt) is made with these options too: a
# precompiled header is only used by sources compiled with the options it was made with.
function(rigloop_test_options target)
  rigloop_target_options(${target})
  # The tests' own code (fixtures, data generation, checks) is compiled at -Og, which comes after
  # the build type's -O3 and wins; the libraries' sources keep their flags. Inline and template
  # code a test shares with a library (Eigen's kernels) may be linked from the test's -Og copy:
  # the same results (no -march, FMA contraction or fast-math in this build), perhaps slower
  # there. 16-47 % less CPU a test source (docs/performance.md, "Build").
  target_compile_options(${target} PRIVATE $<$<CONFIG:Release>:-Og>)
  # GCC 12 reports false -Wmaybe-uninitialized on short std::string assignments inlined into
  # test bodies (GCC bug 105562); the library code keeps the warning.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
endfunction()

# rigloop_include_root(FOLDER OUT_VAR): a directory of the build tree that holds one symbolic link,
# FOLDER -> the source folder, and nothing else. A target whose include path has this root can
# include "FOLDER/x.hpp" and no other folder's headers: the source root itself is on no include
# path, so each library sees only its own folder and those of the libraries it links
# (docs/architecture.md, "Layering, enforced"; checked by the Layering.* tests).
function(rigloop_include_root folder out_var)
  set(root ${PROJECT_BINARY_DIR}/include_roots/${folder})
  file(MAKE_DIRECTORY ${root})
  file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${root}/${folder} SYMBOLIC RESULT result)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "cannot link ${root}/${folder} -> ${PROJECT_SOURCE_DIR}/${folder}: ${result}")
  endif()
  set(${out_var} ${root} PARENT_SCOPE)
endfunction()

# rigloop_add_library(NAME SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# A library per top-level folder (the folder of the calling CMakeLists.txt); its headers are
# included as "folder/file.hpp", through the folder's include root, which is PUBLIC: dependents
# see this folder, the library sees its own and its dependencies' folders only.
function(rigloop_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  get_filename_component(folder ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  rigloop_include_root(${folder} root)
  target_include_directories(${name} PUBLIC ${root})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  rigloop_target_options(${name})
  if(RIGLOOP_SANITIZE)
    target_link_options(${name} INTERFACE -fsanitize=address,undefined)
  endif()
endfunction()

# rigloop_add_unit_test(NAME SOURCES ... DEPS ... [LABELS ...] [TIMEOUT s])
# One GoogleTest executable, registered with ctest per test case. LABELS unit marks the fast tests
# of core, correction, rig_sim and the services parsers that CI also runs sanitized; the target
# `unit_tests` builds just those (scripts/test).
function(rigloop_add_unit_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  if(RIGLOOP_SANITIZE)
    math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * 4")  # ASan + UBSan run 2-4 times slower
  endif()
  if("unit" IN_LIST ARG_LABELS)
    set_property(GLOBAL APPEND PROPERTY RIGLOOP_UNIT_TEST_TARGETS ${name})
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} rigloop_test_support rigloop_test_partition
                        GTest::gtest_main)
  rigloop_test_options(${name})
  # gtest, Eigen and the standard headers come precompiled, made once for all test programs.
  target_precompile_headers(${name} REUSE_FROM rigloop_test_pch)
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}"
    DISCOVERY_TIMEOUT 60)
endfunction()
