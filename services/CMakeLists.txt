# services: DDS nodes, campaign orchestration, config loading, logging, file formats and the
# rigloop CLI. The only folder that sees Fast DDS, spdlog, yaml-cpp and CLI11.
configure_file(version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/version.cpp @ONLY)

# The topic QoS file is compiled in as the last fallback (see config/dds/qos.xml).
file(READ ${PROJECT_SOURCE_DIR}/config/dds/qos.xml RIGLOOP_QOS_XML)
configure_file(dds/embedded_qos.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_qos.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/config/dds/qos.xml)

rigloop_add_library(rigloop_services
  SOURCES
    ${CMAKE_CURRENT_BINARY_DIR}/version.cpp
    ${CMAKE_CURRENT_BINARY_DIR}/embedded_qos.cpp
    logging.cpp
    memory_policy.cpp
    stop_signal.cpp
    supervisor.cpp
    dds/participant.cpp
    messages/campaign_codec.cpp
    messages/drive_codec.cpp
    messages/identification_codec.cpp
    campaign/rig_port.cpp
    campaign/dds_identifier_port.cpp
    campaign/dds_rig_port.cpp
    campaign/dds_multi_channel_plant.cpp
    campaign/graph_campaign.cpp
    campaign/identifier_port.cpp
    io/atomic_file.cpp
    nodes/corrector_node.cpp
    nodes/identifier_node.cpp
    nodes/rig_sim_node.cpp
    nodes/bridge_node.cpp
    bridge/file_exchange.cpp
    bridge/file_exchange_rig.cpp
    bridge/standin_controller.cpp
    cli/node_commands.cpp
    cli/campaign_command.cpp
    io/json_writer.cpp
    io/model_json.cpp
    io/rpc3.cpp
    io/time_history.cpp
    io/units.cpp
    io/csv.cpp
    io/g12_text.cpp
    io/file_bytes.cpp
    cli/identify_command.cpp
    cli/convert_command.cpp
    cli/app.cpp
    cli/dds_commands.cpp
    cli/simulate_command.cpp
    config/campaign_config.cpp
    config/rig_config.cpp
    config/road_rig_config.cpp
    config/yaml_keys.cpp
    cli/reference_command.cpp
    campaign/reference_csv.cpp
    campaign/local_identifier.cpp
    campaign/step_progress.cpp
    campaign/campaign_outcome.cpp
    campaign/campaign.cpp
    campaign/campaign_directory.cpp
    campaign/model_file.cpp
    campaign/multi_channel_campaign.cpp
    campaign/drive_subset_plant.cpp
    campaign/multi_channel_directory.cpp
    campaign/multi_channel_reference.cpp
    cli/multi_channel_campaign_command.cpp
    config/multi_channel_campaign_config.cpp
    io/json_reader.cpp
    report/svg_plot.cpp
    report/xhtml.cpp
    report/campaign_report.cpp
    report/multi_channel_report.cpp
    cli/report_command.cpp
    cli/security_command.cpp
    security/openssl.cpp
    security/pki.cpp
    security/access_documents.cpp
    security/lab_credentials.cpp
  PUBLIC_DEPS rigloop_core rigloop_rig_sim rigloop_correction rigloop_msgs spdlog::spdlog
              Threads::Threads
  PRIVATE_DEPS yaml-cpp CLI11::CLI11 OpenSSL::Crypto)
# The source tree's path is given to the one source that uses it: the other sources' commands do
# not hold it, so a clone at another path gets them (and the precompiled header) from ccache.
set_source_files_properties(dds/participant.cpp PROPERTIES
  COMPILE_DEFINITIONS RIGLOOP_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
# Eigen, spdlog, yaml-cpp and the standard headers most sources include, parsed once. Fast DDS and
# CLI11 are left out: with them every source paid more to load the header than the few that use
# them saved (docs/performance.md, "Build").
target_precompile_headers(rigloop_services PRIVATE
  <algorithm> <chrono> <cmath> <cstdint> <cstdio> <filesystem> <fstream> <functional> <map>
  <memory> <optional> <sstream> <stdexcept> <string> <string_view> <utility> <vector>
  <Eigen/Core> <spdlog/logger.h> <yaml-cpp/yaml.h>)

add_executable(rigloop rigloop_main.cpp)
target_link_libraries(rigloop PRIVATE rigloop_services)
rigloop_target_options(rigloop)
