# correction: stable inversion, the iteration law, stop rules, drive safety, the FRF baseline,
# excitation and reference synthesis. Uses core only (no rig_sim, no DDS, no logging).
# The FFT (Eigen's unsupported kissfft) is instantiated in spectral.cpp only.
# The single-channel sources compiled as one (rigloop_unity_source): 27 % less CPU than one by one.
# The multi-channel ones stay on their own: grouped, they took the same time (paired compiles in
# docs/performance.md, "Build").
rigloop_unity_source(correction_single_channel
  spectral.cpp
  inverse.cpp
  drive_safety.cpp
  error_metrics.cpp
  correction_session.cpp
  session_rules.cpp
  trajectory_learning.cpp
  frame_learning.cpp
  measured_step.cpp
  nonlinear_model.cpp
  change_branch.cpp
  frf.cpp
  excitation.cpp)
rigloop_add_library(rigloop_correction
  SOURCES
    ${correction_single_channel}
    reference_synthesis.cpp
    fatigue.cpp
    psd.cpp
    multi_channel_signals.cpp
    multi_channel_excitation.cpp
    frf_matrix.cpp
    multi_channel_inverse.cpp
    multi_channel_learning.cpp
    multi_channel_session.cpp
  PUBLIC_DEPS rigloop_core)
# Eigen and the standard headers come precompiled, made once for core (core/CMakeLists.txt).
target_precompile_headers(rigloop_correction REUSE_FROM rigloop_core)
