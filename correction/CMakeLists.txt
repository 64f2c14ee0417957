# correction: stable inversion, the iteration law, stop rules, drive safety. Uses core only.
rigloop_add_library(rigloop_correction
  SOURCES
    correction_anchor.cpp
  PUBLIC_DEPS rigloop_core)
