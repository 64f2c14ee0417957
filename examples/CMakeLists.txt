# examples: programs that reproduce published results with the library. They see the headers of
# the libraries they link only (core).
add_executable(paper_table1 paper_table1/main.cpp)
target_link_libraries(paper_table1 PRIVATE rigloop_core)
rigloop_target_options(paper_table1)
add_executable(nonlinear_benchmarks nonlinear_benchmarks/main.cpp)
target_link_libraries(nonlinear_benchmarks PRIVATE rigloop_core)
rigloop_target_options(nonlinear_benchmarks)
