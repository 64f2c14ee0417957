# Layering: each library's include path exposes its own folder and those of the libraries it
# links, nothing else (cmake/RigloopHelpers.cmake, rigloop_include_root), so that core cannot
# include services by mistake. Each test compiles probes with the library's own include
# directories (the transitive ones, as its sources are compiled): the allowed headers must
# compile, the forbidden ones must be "not found" (tests/layering/check_includes.cmake).
function(rigloop_layering_test library)
  cmake_parse_arguments(ARG "" "" "ALLOWED;FORBIDDEN" ${ARGN})
  string(REPLACE "rigloop_" "" short ${library})
  add_test(NAME Layering.${short}
    COMMAND ${CMAKE_COMMAND}
      -DCXX=${CMAKE_CXX_COMPILER}
      "-DINCLUDES=$<TARGET_PROPERTY:${library},INCLUDE_DIRECTORIES>"
      "-DIMPLICIT=${CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES}"
      "-DALLOWED=${ARG_ALLOWED}"
      "-DFORBIDDEN=${ARG_FORBIDDEN}"
      -DWORK=${CMAKE_CURRENT_BINARY_DIR}/layering
      -DNAME=${short}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_includes.cmake)
  set_tests_properties(Layering.${short} PROPERTIES LABELS unit TIMEOUT 120)
endfunction()

# One probe header per folder (small ones: the probes compile them; correction has none without
# Eigen).
set(core_h core/rig_limits.hpp)
set(rig_sim_h rig_sim/noise.hpp)
set(correction_h correction/error_metrics.hpp)
set(idl_h idl/generated_drive.hpp)
set(services_h services/version.hpp)
set(tests_h tests/support/test_paths.hpp)

rigloop_layering_test(rigloop_core
  ALLOWED ${core_h}
  FORBIDDEN ${rig_sim_h} ${correction_h} ${idl_h} ${services_h} ${tests_h})
rigloop_layering_test(rigloop_rig_sim
  ALLOWED ${rig_sim_h} ${core_h}
  FORBIDDEN ${correction_h} ${idl_h} ${services_h} ${tests_h})
rigloop_layering_test(rigloop_correction
  ALLOWED ${correction_h} ${core_h}
  FORBIDDEN ${rig_sim_h} ${idl_h} ${services_h} ${tests_h})
rigloop_layering_test(rigloop_services
  ALLOWED ${services_h} ${idl_h} ${correction_h} ${rig_sim_h} ${core_h}
  FORBIDDEN ${tests_h})
