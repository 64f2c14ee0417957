# fuzz: one libFuzzer target per parser of outside input (docs/fuzzing.md). Built only with
# -DRIGLOOP_BUILD_FUZZERS=ON and clang (cmake/RigloopFuzzing.cmake); scripts/fuzz builds and runs
# them on the seed corpora in fuzz/corpus/<target>/.
set(RIGLOOP_FUZZ_TARGETS
  csv_fuzz
  reference_csv_fuzz
  rig_config_fuzz
  road_rig_config_fuzz
  campaign_config_fuzz
  multi_channel_campaign_config_fuzz
  model_spec_fuzz
  drive_codec_fuzz
  campaign_codec_fuzz
  identification_codec_fuzz
  session_state_fuzz
  multi_channel_model_fuzz
  rpc3_fuzz)

# "fuzz/cdr_input.hpp" through fuzz/'s own include root; the rest comes with rigloop_services.
rigloop_include_root(fuzz fuzz_root)
foreach(target IN LISTS RIGLOOP_FUZZ_TARGETS)
  add_executable(${target} ${target}.cpp)
  target_include_directories(${target} PRIVATE ${fuzz_root})
  target_link_libraries(${target} PRIVATE rigloop_services)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  rigloop_target_options(${target})
endforeach()
# Writes the codec seed corpora (serialised valid messages): fuzz/codec_seeds DIR.
add_executable(codec_seeds codec_seeds.cpp)
target_include_directories(codec_seeds PRIVATE ${fuzz_root})
target_link_libraries(codec_seeds PRIVATE rigloop_services)
rigloop_target_options(codec_seeds)

add_custom_target(fuzzers DEPENDS ${RIGLOOP_FUZZ_TARGETS} codec_seeds)
