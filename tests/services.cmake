# services: DDS layer, message codecs, CLI. DDS tests use the loopback profile on domain ids
# 40-59 (one per test) so the parallel tests of one run never see each other; two runs on one
# machine are kept apart by each test program's own DDS partition (support/test_partition.cpp).
rigloop_add_unit_test(drive_codec_test
  SOURCES drive_codec_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
# Found by the fuzz targets (docs/fuzzing.md): they read the inputs in fuzz/corpus/*/finding-*.
rigloop_add_unit_test(checked_type_test
  SOURCES checked_type_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
# The session-state and multi-channel model fuzzers' committed seeds are of today's schemas
# (docs/fuzzing.md); the model seeds are read by services/campaign/multi_channel_model_file.
rigloop_add_unit_test(fuzz_seeds_test
  SOURCES fuzz_seeds_test.cpp
  DEPS rigloop_services
  LABELS unit
  TIMEOUT 60
  PROGRAM services_data_tests)
rigloop_add_unit_test(rpc3_test
  SOURCES rpc3_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
rigloop_add_unit_test(units_test
  SOURCES units_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
rigloop_add_unit_test(yaml_keys_test
  SOURCES yaml_keys_test.cpp
  DEPS rigloop_services yaml-cpp
  LABELS unit
  PROGRAM services_unit_tests)
# The multi-channel campaign's YAML settings and the drive subset plant (issue 16).
rigloop_add_unit_test(multi_channel_campaign_config_test
  SOURCES multi_channel_campaign_config_test.cpp
  DEPS rigloop_services yaml-cpp
  LABELS unit
  PROGRAM services_unit_tests)
# What a correction.model nonlinear campaign keeps for --resume: vehicle_model_fit.txt and
# model_corrections.csv read back, malformed ones refused naming the line (no simulation).
rigloop_add_unit_test(vehicle_model_file_test
  SOURCES campaign/vehicle_model_file_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
# `rigloop campaign` on the two-post road simulator through the real executable (in process, no
# DDS): one short end-to-end campaign per test, a few seconds each, and the bad-input cases.
rigloop_add_unit_test(multi_channel_campaign_cli_test
  SOURCES campaign/multi_channel_campaign_cli_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 600
  PROGRAM campaign_short_tests_1)
add_dependencies(multi_channel_campaign_cli_test rigloop)
# The same campaign with its rig node over DDS (--mode processes), against in process; a rig
# node killed mid-campaign; the node's own per-channel check; correction.model nonlinear in
# processes mode against in process (domains 185-189, 222).
rigloop_add_unit_test(multi_channel_graph_test
  SOURCES campaign/multi_channel_graph_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500
  PROGRAM campaign_long_tests_1)
add_dependencies(multi_channel_graph_test rigloop)
# The multi-channel corrector node (--attach on a road simulator) against in process, a corrector
# killed and started again, --attach --model, and the refusals, another rig's rig file among them
# (domains 200, 211-214, 220, 221).
rigloop_add_unit_test(multi_channel_corrector_test
  SOURCES campaign/multi_channel_corrector_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500
  PROGRAM campaign_long_tests_2)
add_dependencies(multi_channel_corrector_test rigloop)
# --attach against running nodes: a stopped single-channel corrector ends its front end at once,
# a refusal of input by the corrector is exit 2, a road simulator's campaign stopped in its
# corrector continues with --attach --resume bit for bit (domain 217).
rigloop_add_unit_test(attached_campaign_test
  SOURCES campaign/attached_campaign_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500
  PROGRAM campaign_long_tests_1)
add_dependencies(attached_campaign_test rigloop)
# --resume for the multi-channel campaign: stopped after iteration 0 and 2, resumed bit for bit.
rigloop_add_unit_test(multi_channel_resume_test
  SOURCES campaign/multi_channel_resume_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500)
add_dependencies(multi_channel_resume_test rigloop)
# The multi-channel model.json (--model on a road simulator): the file written and read back, its
# refusals (unit); a campaign given an identified campaign's model plays its drives bit for bit,
# resumes bit for bit, and the command line's --model, in process and over DDS (domain 210)
# (campaign).
rigloop_add_unit_test(multi_channel_model_file_test
  SOURCES campaign/multi_channel_model_file_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
rigloop_add_unit_test(multi_channel_model_test
  SOURCES campaign/multi_channel_model_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 1500)
add_dependencies(multi_channel_model_test rigloop)
rigloop_add_unit_test(campaign_config_test
  SOURCES campaign_config_test.cpp
  DEPS rigloop_services yaml-cpp
  LABELS unit
  PROGRAM services_unit_tests)
rigloop_add_unit_test(dds_participant_test
  SOURCES dds_participant_test.cpp
  DEPS rigloop_services
  TIMEOUT 120
  PROGRAM services_process_tests)
# Domain 43; the two partitions' ping test 225.
rigloop_add_unit_test(cli_test
  SOURCES cli_test.cpp
  DEPS rigloop_services
  TIMEOUT 120
  PROGRAM services_process_tests)
rigloop_add_unit_test(io_test
  SOURCES io_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
rigloop_add_unit_test(campaign_directory_test
  SOURCES campaign/campaign_directory_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
# --resume gives the uninterrupted run's summary bit for bit, in process (issue 15, part 5).
rigloop_add_unit_test(campaign_resume_test
  SOURCES campaign/campaign_resume_test.cpp
  DEPS rigloop_services
  TIMEOUT 600
  LABELS campaign
  PROGRAM campaign_short_tests_1)
# A campaign pointed at a busy campaign directory is refused before it writes a file, on every
# path (runs the rigloop executable; every run refused at once; DDS domains 215-216, never used).
rigloop_add_unit_test(busy_directory_test
  SOURCES campaign/busy_directory_test.cpp
  DEPS rigloop_services
  LABELS unit
  TIMEOUT 300
  PROGRAM services_unit_tests)
add_dependencies(busy_directory_test rigloop)
# A correction drive the rig refuses ends the campaign refused with the best drive kept.
rigloop_add_unit_test(campaign_refusal_test
  SOURCES campaign/campaign_refusal_test.cpp
  DEPS rigloop_services
  TIMEOUT 300
  LABELS campaign)
# rigloop campaign --model and the noise floor, through real processes (domains 110-111).
rigloop_add_unit_test(campaign_model_test
  SOURCES campaign/campaign_model_test.cpp
  DEPS rigloop_services
  TIMEOUT 900
  LABELS campaign
  PROGRAM campaign_medium_tests)
add_dependencies(campaign_model_test rigloop)
rigloop_add_unit_test(dds_rig_port_test
  SOURCES dds_rig_port_test.cpp
  DEPS rigloop_services
  TIMEOUT 180
  PROGRAM services_dds_tests)
add_dependencies(dds_rig_port_test rigloop)
rigloop_add_unit_test(graph_campaign_test
  SOURCES graph_campaign_test.cpp
  DEPS rigloop_services
  TIMEOUT 600
  LABELS campaign
  PROGRAM campaign_short_tests_1)
add_dependencies(graph_campaign_test rigloop)
rigloop_add_unit_test(graph_faults_test
  SOURCES graph_faults_test.cpp
  DEPS rigloop_services
  TIMEOUT 1500
  LABELS campaign
  PROGRAM campaign_long_tests_1)
add_dependencies(graph_faults_test rigloop)
add_dependencies(cli_test rigloop)
# The two executables: what rigloop runs itself, what it hands to rigloop-all (no DDS).
rigloop_add_unit_test(file_commands_test
  SOURCES file_commands_test.cpp
  DEPS rigloop_services CLI11::CLI11
  TIMEOUT 120)
add_dependencies(file_commands_test rigloop)
add_dependencies(dds_participant_test rigloop)

# Multi-host on one machine (network namespaces; skipped where that is impossible).
add_test(NAME multihost.dds_lab_network
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/multihost/dds_lab_test.sh $<TARGET_FILE:rigloop>
          ${PROJECT_SOURCE_DIR})
set_tests_properties(multihost.dds_lab_network PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77
                     LABELS multihost)
# The drive-safety property on the campaign, simulate and rig-node paths (domain 72).
rigloop_add_unit_test(drive_safety_property_test
  SOURCES drive_safety_property_test.cpp
  DEPS rigloop_services
  TIMEOUT 600)
# The campaign outcome (names, exit codes) and the status codec that carries it.
rigloop_add_unit_test(campaign_outcome_test
  SOURCES campaign/campaign_outcome_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
rigloop_add_unit_test(campaign_codec_test
  SOURCES campaign_codec_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
# Every outcome in both modes through real `rigloop campaign` processes (domains 80-85).
rigloop_add_unit_test(campaign_modes_test
  SOURCES campaign/campaign_modes_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 600
  PROGRAM campaign_short_tests_2)
add_dependencies(campaign_modes_test rigloop)
# The campaign report (issue 14): a default in-process campaign, a failed and a refused one.
rigloop_add_unit_test(campaign_report_test
  SOURCES report/campaign_report_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 900
  PROGRAM campaign_medium_tests)
add_dependencies(campaign_report_test rigloop)
rigloop_add_unit_test(svg_plot_test
  SOURCES report/svg_plot_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
# A secured lab (issue 18): the credentials of `rigloop security init` (real OpenSSL) and the
# refusals of check and of a node (no DDS traffic: it refuses before its participant exists).
rigloop_add_unit_test(security_test
  SOURCES security_test.cpp
  DEPS rigloop_services
  TIMEOUT 300
  PROGRAM services_node_tests)
add_dependencies(security_test rigloop)
# The secured process graph on real Fast DDS security plugins, loopback, domains 100-106.
rigloop_add_unit_test(security_graph_test
  SOURCES security_graph_test.cpp
  DEPS rigloop_services
  TIMEOUT 1200
  LABELS campaign)
add_dependencies(security_graph_test rigloop)
