# The layering check behind the Layering.* tests (tests/layering.cmake): compiles one-line probe
# sources `#include "HEADER"` with a library's include path, as a source of that library would
# be compiled, and requires that every header of ALLOWED compiles and every header of FORBIDDEN
# fails as "not found" (any other failure, or a success, fails the check). The ALLOWED probes are
# the control: a broken command line cannot pass the FORBIDDEN ones.
#   cmake -DCXX=compiler -DINCLUDES="dir;dir..." -DIMPLICIT="dir;dir..." -DALLOWED="h;h..."
#         -DFORBIDDEN="h;h..." -DWORK=dir -DNAME=library -P check_includes.cmake
# IMPLICIT: the compiler's own include directories, left out as CMake leaves them out (an
# explicit -I/usr/include would break libstdc++'s #include_next).
cmake_minimum_required(VERSION 3.25)
foreach(var CXX INCLUDES ALLOWED WORK NAME)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "check_includes.cmake: ${var} is not set")
  endif()
endforeach()

set(flags -std=c++20 -fsyntax-only)
foreach(dir IN LISTS INCLUDES)
  if(NOT dir IN_LIST IMPLICIT)
    list(APPEND flags "-I${dir}")
  endif()
endforeach()
file(MAKE_DIRECTORY ${WORK})

# One probe for the allowed headers together (one compile), one per forbidden header (each stops
# at its first line).
function(compile name text)
  set(source ${WORK}/${NAME}_${name}.cpp)
  file(WRITE ${source} "${text}")
  execute_process(COMMAND ${CXX} ${flags} ${source}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  set(rc ${rc} PARENT_SCOPE)
  set(out "${out}" PARENT_SCOPE)
endfunction()

set(text "")
foreach(header IN LISTS ALLOWED)
  string(APPEND text "#include \"${header}\"\n")
endforeach()
compile(allowed "${text}")
if(rc EQUAL 0)
  message(STATUS "${NAME} includes ${ALLOWED}: compiles, as it must")
else()
  message(SEND_ERROR "${NAME} cannot include all of ${ALLOWED}, which it may use:\n${out}")
endif()

foreach(header IN LISTS FORBIDDEN)
  string(MAKE_C_IDENTIFIER "${header}" id)
  compile(${id} "#include \"${header}\"\n")
  string(REPLACE "." "\\." header_re "${header}")
  # gcc: "fatal error: services/x.hpp: No such file or directory"; clang: "'services/x.hpp' file
  # not found".
  set(not_found_re "${header_re}'?: No such file or directory|'${header_re}' file not found")
  if(rc EQUAL 0)
    message(SEND_ERROR "${NAME} can include ${header}: its include path exposes a folder it must not use")
  elseif(out MATCHES "${not_found_re}")
    message(STATUS "${NAME} includes ${header}: not found, as it must be")
  else()
    message(SEND_ERROR "${NAME} including ${header} failed for another reason than not found:\n${out}")
  endif()
endforeach()
