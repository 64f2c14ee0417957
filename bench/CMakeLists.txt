# bench: Google Benchmark programs. Figures go to docs/performance.md with the command that
# produced them. Each area lists its programs in its own bench/<area>.cmake.
function(rigloop_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  # The headers come with the libraries in DEPS (their include roots), nothing else.
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  rigloop_target_options(${name})
endfunction()

file(GLOB area_lists CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
list(SORT area_lists)
foreach(area_list IN LISTS area_lists)
  include(${area_list})
endforeach()
