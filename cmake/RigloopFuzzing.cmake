# RIGLOOP_BUILD_FUZZERS: every target, generated code included, is compiled with clang's
# libFuzzer coverage hooks (fuzzer-no-link) on top of ASan + UBSan (RIGLOOP_SANITIZE, implied), so
# the fuzz targets in fuzz/ see coverage and memory / undefined-behaviour errors of the parsers
# and of all they call. The same build also runs the sanitized tests (scripts/test --sanitize and
# scripts/fuzz share build-sanitize/): one instrumented build of the libraries instead of two.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "RIGLOOP_BUILD_FUZZERS needs clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}: "
                      "configure with -DCMAKE_CXX_COMPILER=clang++-14 (scripts/fuzz does)")
endif()
set(RIGLOOP_SANITIZE ON)
# An UBSan report is an error (the fuzzer keeps the input, a test fails), not a line in a log.
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                    -fno-omit-frame-pointer)
add_link_options(-fsanitize=address,undefined)
