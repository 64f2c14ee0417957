# idl: fastddsgen generates the C++ message types at build time, into the build tree only.
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(RIGLOOP_IDLS drive identification campaign)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated/rigloop_msgs)
set(gen_sources)
foreach(idl IN LISTS RIGLOOP_IDLS)
  set(outputs ${gen_dir}/${idl}.h ${gen_dir}/${idl}.cxx
              ${gen_dir}/${idl}PubSubTypes.h ${gen_dir}/${idl}PubSubTypes.cxx)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir} ${CMAKE_CURRENT_BINARY_DIR}/fastddsgen_tmp
    # -t: its preprocessed copy (NAME.idl.cc) goes to the build tree, not /tmp, where it stayed.
    COMMAND ${FASTDDSGEN} -replace -t ${CMAKE_CURRENT_BINARY_DIR}/fastddsgen_tmp -d ${gen_dir}
            ${CMAKE_CURRENT_SOURCE_DIR}/${idl}.idl
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${idl}.idl
    COMMENT "fastddsgen ${idl}.idl"
    VERBATIM)
  list(APPEND gen_sources ${gen_dir}/${idl}.cxx ${gen_dir}/${idl}PubSubTypes.cxx)
endforeach()

# Generated code is not ours: compile it without the project's warning flags.
add_library(rigloop_msgs STATIC ${gen_sources})
target_include_directories(rigloop_msgs PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(rigloop_msgs PUBLIC fastcdr fastrtps)
# idl/generated_*.hpp, the one way in to the generated types; only services links rigloop_msgs.
rigloop_include_root(idl idl_root)
target_include_directories(rigloop_msgs PUBLIC ${idl_root})
