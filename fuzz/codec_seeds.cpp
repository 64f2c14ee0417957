// Writes the seed corpora of the binary-format fuzz targets: valid DDS messages, serialised as
// they travel (flags byte, then the CDR payload; fuzz/cdr_input.hpp), in today's layouts and,
// named *_before_*, in the layouts older peers write (services/messages/older_layout.hpp: the
// fields before an append, written here field by field), the two session state files (one
// channel, several channels) and two small multi-channel model.json files (a state-space model
// with a low band, an H1 table). FuzzSeeds.CodecSeedsAreTodaysLayoutsOrNamedOlder checks them.
// Run by hand after a message type or the state format changes:
//   build-sanitize/fuzz/codec_seeds fuzz/corpus
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>

#include "correction/correction_session.hpp"
#include "correction/multi_channel_session.hpp"
#include "fuzz/cdr_input.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
#include "services/messages/campaign_codec.hpp"
#include "services/messages/identification_codec.hpp"

namespace {

using namespace rigloop;

void Write(const std::filesystem::path& dir, const std::string& name,
           const std::vector<std::uint8_t>& bytes) {
  std::filesystem::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

Eigen::VectorXd Ramp(Eigen::Index n) { return Eigen::VectorXd::LinSpaced(n, -1e-3, 1e-3); }

// A seed in an older peer's layout: flags, the encapsulation, then what `write` writes.
template <class Write>
std::vector<std::uint8_t> OlderSeed(std::uint8_t flags, Write write) {
  std::vector<char> bytes(1 << 16);
  eprosima::fastcdr::FastBuffer buffer(bytes.data(), bytes.size());
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                             eprosima::fastcdr::Cdr::DDS_CDR);
  cdr.serialize_encapsulation();
  write(cdr);
  std::vector<std::uint8_t> out{flags};
  out.insert(out.end(), bytes.begin(), bytes.begin() + cdr.getSerializedDataLength());
  return out;
}

// The fields every layout of a message starts with, as the first layout wrote them.
void RequestBeforeChannels(const msg::CampaignRequest& m, eprosima::fastcdr::Cdr& cdr) {
  cdr << m.rig_id() << m.campaign_id() << m.sample_rate_hz() << m.samples() << m.reference()
      << m.checksum() << m.config_yaml() << m.output_dir() << m.resume() << m.model_json();
}
void StatusBeforeChannels(const msg::CampaignStatus& m, eprosima::fastcdr::Cdr& cdr) {
  cdr << m.rig_id() << m.campaign_id() << static_cast<std::uint32_t>(m.phase()) << m.finished()
      << static_cast<std::uint32_t>(m.outcome()) << m.iteration() << m.rel_rms_error_percent()
      << m.peak_error() << m.drive_peak() << m.clipped() << m.rolled_back() << m.rollbacks()
      << m.replays() << m.model_spec() << m.message() << m.summary_json();
}
void RigInfoLimits(const msg::RigInfo& m, eprosima::fastcdr::Cdr& cdr) {
  cdr << m.rig_id() << m.kind() << m.sample_rate_hz() << m.stroke_m() << m.velocity_m_s()
      << m.acceleration_m_s2() << m.force_n();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: codec_seeds CORPUS_DIR\n";
    return 2;
  }
  const std::filesystem::path root = argv[1];

  services::DriveRecord drive;
  drive.rig_id = "rig-a";
  drive.campaign_id = "c1";
  drive.iteration = 2;
  drive.sample_rate_hz = 1024;
  drive.drive_m = Ramp(8);
  Write(root / "drive_codec_fuzz", "drive", fuzz::Serialize<msg::DriveFilePubSub>(0x00, services::ToMessage(drive)));

  services::ResponseRecord response;
  response.rig_id = "rig-a";
  response.campaign_id = "c1";
  response.iteration = 2;
  response.sample_rate_hz = 1024;
  response.displacement_m = Ramp(6);
  response.force_n = Ramp(6) * 1e6;
  response.error = "";
  Write(root / "drive_codec_fuzz", "response_force",
        fuzz::Serialize<msg::ResponsePubSub>(0x01, services::ToMessage(response)));
  response.force_n.resize(0);
  response.rejected = true;
  response.error = "stroke";
  Write(root / "drive_codec_fuzz", "response_rejected",
        fuzz::Serialize<msg::ResponsePubSub>(0x01, services::ToMessage(response)));

  services::RigInfoRecord info;
  info.rig_id = "rig-a";
  info.kind = "msp25-sim";
  info.sample_rate_hz = 1024;
  info.limits.stroke_m = 0.125;
  info.limits.velocity_m_s = 2;
  info.limits.force_n = 25000;
  Write(root / "drive_codec_fuzz", "rig_info", fuzz::Serialize<msg::RigInfoPubSub>(0x02, services::ToMessage(info)));
  // An older rig node's: before the channels (the build before the road simulators) and before
  // the noise (inserted after force_n), both with a node id and a claim.
  info.measurement_noise_rms_m = 2.28e-6;
  info.node_id = "0123456789abcdef01234567";
  info.announced_ns = 1700000000000000000u;
  info.serving_campaign_id = "c1";
  const msg::RigInfo older_info = services::ToMessage(info);
  Write(root / "drive_codec_fuzz", "rig_info_before_channels",
        OlderSeed(0x02, [&](eprosima::fastcdr::Cdr& cdr) {
          RigInfoLimits(older_info, cdr);
          cdr << older_info.measurement_noise_rms_m() << older_info.node_id()
              << older_info.announced_ns() << older_info.serving_campaign_id();
        }));
  Write(root / "drive_codec_fuzz", "rig_info_before_noise",
        OlderSeed(0x02, [&](eprosima::fastcdr::Cdr& cdr) {
          RigInfoLimits(older_info, cdr);
          cdr << older_info.node_id() << older_info.announced_ns()
              << older_info.serving_campaign_id();
        }));
  info.measurement_noise_rms_m = 0.0;
  info.node_id.clear();
  info.announced_ns = 0;
  info.serving_campaign_id.clear();

  // A multi-channel rig (a two-post road simulator): its channels in RigInfo, a drive of two
  // named channels and a response of three.
  info.kind = "road-sim";
  info.drive_channels = {{"front.drive", info.limits}, {"rear.drive", info.limits}};
  info.response_channels = {
      {"front.displacement", rig_sim::ChannelQuantity::kDisplacement, 1e-6},
      {"front.force", rig_sim::ChannelQuantity::kForce, 2.0},
      {"body.front.acceleration", rig_sim::ChannelQuantity::kAcceleration, 0.01}};
  // A road simulator's node of the build before config_digest (the channels, no digest) and of
  // the one before config_values (the digest, no values).
  const auto with_channels = [&](const char* name, bool digest) {
    const msg::RigInfo m = services::ToMessage(info);
    Write(root / "drive_codec_fuzz", name, OlderSeed(0x02, [&](eprosima::fastcdr::Cdr& cdr) {
            RigInfoLimits(m, cdr);
            cdr << m.measurement_noise_rms_m() << m.node_id() << m.announced_ns()
                << m.serving_campaign_id() << m.drive_channels() << m.response_channels();
            if (digest) cdr << m.config_digest();
          }));
  };
  with_channels("rig_info_before_digest", false);
  info.config_digest = "fnv1a64:0123456789abcdef";
  with_channels("rig_info_before_values", true);
  info.config_values = "model: two_post_halfcar\nbody.sprung_mass_kg: 700\n";
  Write(root / "drive_codec_fuzz", "rig_info_multi_channel",
        fuzz::Serialize<msg::RigInfoPubSub>(0x02, services::ToMessage(info)));
  services::DriveRecord multi = drive;
  multi.drive_m.resize(0);
  multi.channel_names = {"front.drive", "rear.drive"};
  multi.channels_m = Eigen::MatrixXd(4, 2);
  multi.channels_m << Ramp(4), -Ramp(4);
  Write(root / "drive_codec_fuzz", "drive_multi_channel",
        fuzz::Serialize<msg::DriveFilePubSub>(0x00, services::ToMessage(multi)));
  services::ResponseRecord multi_response;
  multi_response.rig_id = "rig-a";
  multi_response.campaign_id = "c1";
  multi_response.iteration = 2;
  multi_response.sample_rate_hz = 1024;
  multi_response.channel_names = {"front.displacement", "front.force", "body.front.acceleration"};
  multi_response.channels = Eigen::MatrixXd(4, 3);
  multi_response.channels << Ramp(4), Ramp(4) * 1e6, Ramp(4) * 1e3;
  Write(root / "drive_codec_fuzz", "response_multi_channel",
        fuzz::Serialize<msg::ResponsePubSub>(0x01, services::ToMessage(multi_response)));

  services::CampaignRequestRecord request;
  request.rig_id = "rig-a";
  request.campaign_id = "c1";
  request.sample_rate_hz = 1024;
  request.reference_m = Ramp(5);
  request.config_yaml = "correction:\n  max_iterations: 3\ncandidates: [\"arx:4,3,1\"]\n";
  request.output_dir = "campaigns/x";
  Write(root / "campaign_codec_fuzz", "request",
        fuzz::Serialize<msg::CampaignRequestPubSub>(0x00, services::ToMessage(request)));
  const msg::CampaignRequest older_request = services::ToMessage(request);
  Write(root / "campaign_codec_fuzz", "request_before_channels",
        OlderSeed(0x00, [&](eprosima::fastcdr::Cdr& cdr) {
          RequestBeforeChannels(older_request, cdr);
        }));

  services::CampaignRequestRecord multi_request = request;
  multi_request.config_yaml = "orders: [8]\ncorrection:\n  max_iterations: 2\n";
  multi_request.settings_schema = services::kMultiChannelSettingsSchema;
  multi_request.reference_channels = {"front.displacement", "body.front.acceleration"};
  multi_request.reference_units = {"m", "m/s^2"};
  multi_request.reference = Eigen::MatrixXd(5, 2);
  multi_request.reference << Ramp(5), Ramp(5) * 1e3;
  Write(root / "campaign_codec_fuzz", "request_before_rig_yaml",
        OlderSeed(0x00, [&](eprosima::fastcdr::Cdr& cdr) {
          const msg::CampaignRequest m = services::ToMessage(multi_request);
          RequestBeforeChannels(m, cdr);
          cdr << m.settings_schema() << m.reference_channels() << m.reference_units();
        }));
  multi_request.rig_yaml = "model: two_post_halfcar\nrig_id: rig-a\n";
  Write(root / "campaign_codec_fuzz", "request_multi_channel",
        fuzz::Serialize<msg::CampaignRequestPubSub>(0x00, services::ToMessage(multi_request)));

  services::CampaignStatusRecord status;
  status.rig_id = "rig-a";
  status.campaign_id = "c1";
  status.phase = services::CampaignPhase::kIterating;
  status.iteration = 1;
  status.rel_rms_error_percent = 1.5;
  status.model_spec = "arx:4,3,1";
  status.message = "iteration 1";
  Write(root / "campaign_codec_fuzz", "status",
        fuzz::Serialize<msg::CampaignStatusPubSub>(0x01, services::ToMessage(status)));
  const msg::CampaignStatus older_status = services::ToMessage(status);
  Write(root / "campaign_codec_fuzz", "status_before_channels",
        OlderSeed(0x01, [&](eprosima::fastcdr::Cdr& cdr) {
          StatusBeforeChannels(older_status, cdr);
        }));
  services::CampaignStatusRecord multi_status = status;
  multi_status.channels = {"front.displacement", "rear.displacement"};
  multi_status.channel_rel_rms_error_percent = {1.5, 0.75};
  Write(root / "campaign_codec_fuzz", "status_multi_channel",
        fuzz::Serialize<msg::CampaignStatusPubSub>(0x01, services::ToMessage(multi_status)));
  Write(root / "campaign_codec_fuzz", "status_before_input_refused",
        OlderSeed(0x01, [&](eprosima::fastcdr::Cdr& cdr) {
          const msg::CampaignStatus m = services::ToMessage(multi_status);
          StatusBeforeChannels(m, cdr);
          cdr << m.channels() << m.channel_rel_rms_error_percent();
        }));
  status.finished = true;
  status.outcome = services::CampaignOutcome::kRefused;
  status.rolled_back = true;
  status.rollbacks = 1;
  status.summary_json = "{\"schema\": \"rigloop.campaign/1\", \"status\": \"refused\"}\n";
  Write(root / "campaign_codec_fuzz", "status_final",
        fuzz::Serialize<msg::CampaignStatusPubSub>(0x01, services::ToMessage(status)));
  const msg::CampaignStatus older_final = services::ToMessage(status);
  Write(root / "campaign_codec_fuzz", "status_final_before_channels",
        OlderSeed(0x01, [&](eprosima::fastcdr::Cdr& cdr) {
          StatusBeforeChannels(older_final, cdr);
        }));
  services::CampaignStatusRecord refused;
  refused.rig_id = "rig-a";
  refused.campaign_id = "c2";
  refused.finished = true;
  refused.outcome = services::CampaignOutcome::kFailed;
  refused.message = "campaign c2: reference.csv: the reference exceeds the stroke";
  refused.input_refused = true;
  Write(root / "campaign_codec_fuzz", "status_refused",
        fuzz::Serialize<msg::CampaignStatusPubSub>(0x01, services::ToMessage(refused)));

  services::IdentificationJob job;
  job.rig_id = "rig-a";
  job.campaign_id = "c1";
  job.request_id = 1;
  job.sample_period_s = 1.0 / 1024;
  job.input = Ramp(6);
  job.output = Ramp(6) * 0.5;
  job.candidates = {"arx:2,2,1", "ssest:2"};
  job.estimation_end = 4;
  job.validation_begin = 4;
  job.detrend = "mean";
  Write(root / "identification_codec_fuzz", "request",
        fuzz::Serialize<msg::IdentificationRequestPubSub>(0x00, services::ToMessage(job)));

  services::IdentificationOutcome outcome;
  services::CandidateResult poly;
  poly.spec = "arx:2,2,1";
  poly.structure = "arx";
  poly.status = "converged";
  poly.orders = {2, 2, 1};
  poly.coefficients.kind = services::ModelCoefficients::Kind::kPolynomial;
  poly.coefficients.a = Eigen::Vector3d(1.0, -0.5, 0.1);
  poly.coefficients.b = Eigen::Vector3d(0.0, 0.3, 0.2);
  poly.coefficients.c = Eigen::VectorXd::Ones(1);
  poly.coefficients.d = Eigen::VectorXd::Ones(1);
  poly.coefficients.f = Eigen::VectorXd::Ones(1);
  poly.coefficients.nk = 1;
  services::CandidateResult ss;
  ss.spec = "ssest:2";
  ss.structure = "ssest";
  ss.status = "converged";
  ss.orders = {2};
  ss.coefficients.kind = services::ModelCoefficients::Kind::kStateSpace;
  ss.coefficients.ss_a = Eigen::Matrix2d{{0.5, 0.1}, {0.0, 0.3}};
  ss.coefficients.ss_b = Eigen::Vector2d(1.0, 0.5);
  ss.coefficients.ss_c = Eigen::RowVector2d(1.0, 0.0);
  ss.coefficients.ss_d = Eigen::MatrixXd::Zero(1, 1);
  ss.coefficients.ss_k = Eigen::Vector2d(0.1, 0.0);
  ss.coefficients.x0 = Eigen::Vector2d::Zero();
  outcome.models = {poly, ss};
  outcome.ranking = {"ssest:2", "arx:2,2,1"};
  outcome.chosen = 1;
  Write(root / "identification_codec_fuzz", "model_update",
        fuzz::Serialize<msg::ModelUpdatePubSub>(0x01, services::ToMessage(outcome, "rig-a", "c1", 1)));

  correction::SessionState state;
  state.sample_rate_hz = 1024;
  state.reference_m = Ramp(4);
  state.limits = info.limits;
  state.pending.index = 1;
  state.pending.drive_m = Ramp(4) * 0.9;
  state.best_index = 0;
  state.best_error_percent = 2.5;
  state.best_drive_m = Ramp(4);
  state.best_error_m = Ramp(4) * 0.01;
  state.history.emplace_back();
  state.history.back().note = "first";
  // The replay scatter's fields (rigloop.correction_session/4), away from their defaults.
  state.history.emplace_back();
  state.history.back().index = 1;
  state.history.back().within_scatter = true;
  state.history.emplace_back();
  state.history.back().index = 2;
  state.history.back().repeat = true;
  state.pending.repeat = true;
  state.noise_floor_percent = 0.0345;
  state.streak_excess_percent = 0.004;
  state.best_replays = 2;
  state.best_error_sum_m = Ramp(4) * 0.02;
  state.best_error_square_sum = 2e-10;
  state.best_rel_square_sum = 12.5;
  // The frames' learned sums (rigloop.correction_session/6).
  state.learned_frames.emplace_back();
  state.learned_frames.back().pairs = 1;
  state.learned_frames.back().noise = 1e-12;
  state.learned_frames.back().cross = Eigen::VectorXcd::Constant(3, {1e-6, -2e-6});
  state.learned_frames.back().power = Eigen::VectorXd::Constant(3, 4e-6);
  // The nonlinear model's normal equations (rigloop.correction_session/7).
  state.nonlinear_sums.replays = 1;
  state.nonlinear_sums.residual_square = 3e-9;
  state.nonlinear_sums.gram = Eigen::MatrixXd::Identity(2, 2) * 1e-6;
  state.nonlinear_sums.moment = Eigen::VectorXd::Constant(2, 5e-7);
  // The widened band (rigloop.correction_session/8).
  state.band_high_hz = 300.0;
  // The measured gains of the next learned step (rigloop.correction_session/9).
  state.measured_gains = Eigen::VectorXd::Constant(2, 0.6);
  // The change branch's parameters (rigloop.correction_session/10).
  state.change_theta = Eigen::Vector2d(1e-6, -2e-6);
  const std::string text = correction::SerializeSessionState(state);
  Write(root / "session_state_fuzz", "state",
        std::vector<std::uint8_t>(text.begin(), text.end()));

  // A multi-channel campaign's state (rigloop.multi_channel_session/6): two drives, two
  // controlled channels, least-squares learning with the /4 prior and noise options, the /5
  // ride band's and the /6 high band's step gains away from their defaults and one pair's sums.
  correction::MultiChannelSessionState multi_state;
  multi_state.sample_rate_hz = 1024;
  multi_state.reference = Eigen::MatrixXd(4, 2);
  multi_state.reference << Ramp(4), -Ramp(4);
  multi_state.drives = {{"front.drive", info.limits}, {"rear.drive", info.limits}};
  multi_state.controlled = {"front.displacement", "rear.displacement"};
  multi_state.options.learning.mode = correction::MatrixLearningMode::kLeastSquares;
  multi_state.options.learning.prior = correction::MatrixLearningPrior::kMeasured;
  multi_state.options.learning.noise = correction::MatrixLearningNoise::kResidual;
  multi_state.options.learning.step_gain_low = 0.9;
  multi_state.options.learning.step_gain_low_hz = 4.0;
  multi_state.options.learning.step_gain_high = 0.5;
  multi_state.options.learning.step_gain_high_hz = 60.0;
  multi_state.pending.index = 1;
  multi_state.pending.drive_m = multi_state.reference * 0.9;
  multi_state.pending.gain = 1.0;
  multi_state.pending.scale = {1.0, 1.0};
  multi_state.best_index = 0;
  multi_state.best_error_percent = 2.5;
  multi_state.best_channel_percent = {2.0, 3.0};
  multi_state.best_drive_m = multi_state.reference;
  multi_state.best_error = multi_state.reference * 0.01;
  multi_state.learned.pairs = 1;
  multi_state.learned.uu = Eigen::MatrixXcd::Constant(3, 4, {1e-6, 0.0});
  multi_state.learned.yu = Eigen::MatrixXcd::Constant(3, 4, {2e-6, -1e-6});
  multi_state.learned.yy = Eigen::MatrixXd::Constant(3, 2, 4e-6);
  multi_state.learned.noise = Eigen::VectorXd::Constant(2, 1e-12);
  const std::string multi_text = correction::SerializeMultiChannelState(multi_state);
  Write(root / "session_state_fuzz", "multi_channel_state",
        std::vector<std::uint8_t>(multi_text.begin(), multi_text.end()));

  // Multi-channel model.json (rigloop.multi_channel_model/1): 2 drives, 2 controlled channels,
  // an H1 of 4 bins; a second-order state-space model with a low band, and the frf form.
  services::MultiChannelModel model;
  model.method = services::MultiChannelMethod::kSubspace;
  model.name = "ss(2, moesp) + low ss(2, /16)";
  model.sample_rate_hz = 1024;
  model.drives = {"front.drive", "rear.drive"};
  model.drive_units = {"m", "m"};
  model.controlled = {"front.displacement", "body.front.acceleration"};
  model.controlled_units = {"m", "m/s^2"};
  Eigen::MatrixXd a(2, 2), b(2, 2), c(2, 2), d = Eigen::MatrixXd::Zero(2, 2);
  a << 0.9, 0.1, -0.1, 0.8;
  b << 1.0, 0.5, 0.0, 1.0;
  c << 0.1, 0.0, 2.0, -1.0;
  model.state_space = core::StateSpaceModel(a, b, c, d, {}, {}, 1.0 / 1024);
  model.low_band_hz = 20.0;
  model.low_band_decimation = 16;
  model.low_band = core::StateSpaceModel(a * 0.5, b, c, d, {}, {}, 16.0 / 1024);
  model.h1.sample_rate_hz = 1024;
  model.h1.segments = 9;
  model.h1.frequency_hz = Eigen::VectorXd::LinSpaced(4, 0.0, 3.0);
  model.h1.excited = Eigen::VectorXd::Ones(4);
  model.h1.excited[0] = 0.0;
  model.h1.multiple_coherence = Eigen::MatrixXd::Constant(4, 2, 0.95);
  for (int k = 0; k < 4; ++k) {
    model.h1.response.push_back(Eigen::MatrixXcd::Constant(2, 2, {0.5 + 0.1 * k, -0.25 * k}));
  }
  model.check.ok = true;
  model.check.max_factor = 0.25;
  model.check.worst_frequency_hz = 2.0;
  model.check.checked_bins = 3;
  model.check.message = "max sigma 0.25 at 2 Hz over 3 bins";
  model.candidates = {"ss(2, moesp): 0.25 at 2 Hz"};
  const std::string ss_text = services::MultiChannelModelJson(model);
  Write(root / "multi_channel_model_fuzz", "model_ss",
        std::vector<std::uint8_t>(ss_text.begin(), ss_text.end()));
  model.method = services::MultiChannelMethod::kFrf;
  model.name = "H1";
  model.low_band_hz = 0.0;
  const std::string frf_text = services::MultiChannelModelJson(model);
  Write(root / "multi_channel_model_fuzz", "model_frf",
        std::vector<std::uint8_t>(frf_text.begin(), frf_text.end()));
  return 0;
}
