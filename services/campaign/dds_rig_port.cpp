#include "services/campaign/dds_rig_port.hpp"

#include <sstream>
#include <stdexcept>
#include <thread>

#include <spdlog/logger.h>

#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/drive_codec.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

std::string WriterId(const eprosima::fastrtps::rtps::GUID_t& guid) {
  std::ostringstream text;
  text << guid;
  return text.str();
}

std::string NodeName(const RigInfoRecord& info) {
  return info.node_id.empty() ? std::string("(unnamed)") : info.node_id;
}

bool SameLimits(const core::RigLimits& a, const core::RigLimits& b) {
  return a.stroke_m == b.stroke_m && a.velocity_m_s == b.velocity_m_s &&
         a.acceleration_m_s2 == b.acceleration_m_s2 && a.force_n == b.force_n;
}

// Same rate and limits (and channels): a restarted node of the same rig, not another rig under
// its id.
bool SameRig(const RigInfoRecord& a, const RigInfoRecord& b) {
  if (a.drive_channels.size() != b.drive_channels.size() ||
      a.response_channels.size() != b.response_channels.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.drive_channels.size(); ++i) {
    if (a.drive_channels[i].name != b.drive_channels[i].name ||
        !SameLimits(a.drive_channels[i].limits, b.drive_channels[i].limits)) {
      return false;
    }
  }
  for (std::size_t i = 0; i < a.response_channels.size(); ++i) {
    if (a.response_channels[i].name != b.response_channels[i].name ||
        a.response_channels[i].quantity != b.response_channels[i].quantity) {
      return false;
    }
  }
  return a.kind == b.kind && a.sample_rate_hz == b.sample_rate_hz &&
         SameLimits(a.limits, b.limits);
}

std::string Limits(const RigInfoRecord& info) {
  std::ostringstream text;
  text << info.kind << ", " << info.sample_rate_hz << " Hz, ";
  if (info.multi_channel()) {
    text << info.drive_channels.size() << " drive channels, " << info.response_channels.size()
         << " response channels";
  } else {
    text << "stroke " << info.limits.stroke_m << " m, velocity " << info.limits.velocity_m_s
         << " m/s";
  }
  return text.str();
}

}  // namespace

struct DdsRigPort::Endpoints {
  explicit Endpoints(dds::Participant& participant)
      : drives(participant, dds::kDriveTopic.topic, dds::kDriveTopic.writer_profile),
        responses(participant, dds::kResponseTopic.topic, dds::kResponseTopic.reader_profile),
        rig_info(participant, dds::kRigInfoTopic.topic, dds::kRigInfoTopic.reader_profile) {
    rig_info.WatchWriters();
  }

  dds::Writer<msg::DriveFile, msg::DriveFilePubSub> drives;
  dds::Reader<msg::Response, msg::ResponsePubSub> responses;
  dds::Reader<msg::RigInfo, msg::RigInfoPubSub> rig_info;

  // A rig node is there to answer: it reads our drives and its response writer is alive.
  bool RigPresent() const { return drives.matched() > 0 && responses.present_writers() > 0; }

  // Since the previous call, a rig node died (liveliness lost) or a new one joined (it missed
  // the drive: drives are VOLATILE). A restart may do both within one lease period, so the
  // alive count alone cannot tell.
  bool RigChanged() {
    const int joined = drives.total_matched();
    const int writers = responses.matched();
    const bool changed = responses.WritersLostSinceLastCheck() > 0 || joined > known_readers ||
                         writers < known_writers;
    known_readers = joined;
    known_writers = writers;
    return changed;
  }

  int known_readers = 0;
  int known_writers = 0;
};

int DdsRigPort::AliveNodes() const {
  int alive = 0;
  for (const auto& [id, node] : nodes_) alive += node.alive ? 1 : 0;
  return alive;
}

bool DdsRigPort::UpdateNodes() {
  bool changed = false;
  // Announcements first, then what happened to their writers: a node that announced and left
  // between two calls must not stay behind as a live node.
  while (auto taken = endpoints_->rig_info.TakeWithWriter(milliseconds(0))) {
    if (taken->first.rig_id() != options_.rig_id) continue;
    try {
      RigInfoRecord info = FromMessage(taken->first);
      // The node is who wrote the announcement (a node that does not name itself, as
      // `rigloop dds echo`, is still one node).
      info.node_id = dds::NodeId(taken->second.guidPrefix);
      const bool joined = nodes_.find(info.node_id) == nodes_.end();
      if (joined) {
        log_->info("rig node {} announces '{}' ({})", NodeName(info), options_.rig_id,
                   Limits(info));
      }
      changed = changed || joined;
      const std::string id = info.node_id;
      const std::uint64_t joined_at = joined ? ++joins_ : nodes_[id].joined;
      nodes_[id] = Node{std::move(info), WriterId(taken->second), true, joined_at};
    } catch (const MessageRejected& e) {
      log_->warn("ignored rig info: {}", e.what());
    }
  }
  // A writer that lost its liveliness is set aside (it may come back from a blip); one that
  // unmatched is gone for good.
  for (const auto& event : endpoints_->rig_info.WriterEvents()) {
    const std::string id = WriterId(event.writer);
    if (event.kind == dds::WriterEvent::kAlive) {
      not_alive_.erase(id);
    } else if (event.kind == dds::WriterEvent::kNotAlive) {
      not_alive_.insert(id);
    } else {
      gone_.insert(id);
    }
  }
  for (auto it = nodes_.begin(); it != nodes_.end();) {
    Node& node = it->second;
    if (gone_.count(node.writer) > 0) {
      log_->info("rig node {} of '{}' is gone", NodeName(node.info), options_.rig_id);
      it = nodes_.erase(it);
      changed = true;
      continue;
    }
    const bool alive = not_alive_.count(node.writer) == 0;
    if (alive != node.alive) {
      log_->info("rig node {} of '{}' is {}", NodeName(node.info), options_.rig_id,
                 alive ? "alive again" : "not alive");
      changed = true;
    }
    node.alive = alive;
    ++it;
  }
  return changed;
}

bool DdsRigPort::Bind(milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  const Node* chosen = nullptr;
  while (!StopRequested()) {
    UpdateNodes();
    chosen = nullptr;
    const Node* newest = nullptr;
    for (const auto& [id, node] : nodes_) {
      if (node.alive && (newest == nullptr || node.joined > newest->joined)) newest = &node;
    }
    if (AliveNodes() == 1) chosen = newest;
    if (AliveNodes() > 1 && !info_.rig_id.empty() && newest->joined > bound_joined_) {
      chosen = newest;  // the replacement of the bound node (see the header)
    }
    if (chosen != nullptr) break;
    if (Clock::now() >= deadline) {
      if (AliveNodes() == 0) return false;
      std::string names;
      for (const auto& [id, node] : nodes_) {
        if (!node.alive) continue;
        names += (names.empty() ? "" : ", ") + NodeName(node.info) + " (" + Limits(node.info) + ")";
      }
      throw std::runtime_error(std::to_string(AliveNodes()) + " rig nodes answer for rig '" +
                               options_.rig_id + "': " + names +
                               "; refusing to play until one of them is stopped");
    }
    std::this_thread::sleep_for(milliseconds(50));
  }
  if (chosen == nullptr) return false;
  const RigInfoRecord& node = chosen->info;
  if (!info_.rig_id.empty()) {  // bound before: a replacement must be the same rig
    if (node.node_id != info_.node_id && !SameRig(node, info_)) {
      throw std::runtime_error("rig '" + options_.rig_id + "' is now announced by node " +
                               NodeName(node) + " (" + Limits(node) + ") instead of node " +
                               NodeName(info_) + " (" + Limits(info_) +
                               "): another rig under the same id; refusing to go on");
    }
    if (node.node_id != info_.node_id) {
      log_->warn("rig '{}' is now node {} (was {})", options_.rig_id, NodeName(node),
                 NodeName(info_));
    }
  }
  info_ = node;
  bound_joined_ = chosen->joined;
  return true;
}

DdsRigPort::DdsRigPort(dds::Participant& participant, const DdsRigPortOptions& options,
                       std::shared_ptr<spdlog::logger> log)
    : endpoints_(std::make_unique<Endpoints>(participant)),
      options_(options),
      log_(std::move(log)) {
  const auto deadline = Clock::now() + options_.discovery_timeout;
  while (nodes_.empty() && Clock::now() < deadline && !StopRequested()) {
    UpdateNodes();
    if (nodes_.empty()) std::this_thread::sleep_for(milliseconds(50));
  }
  if (nodes_.empty()) {
    throw std::runtime_error("no rig node announced rig '" + options_.rig_id + "' within " +
                             std::to_string(options_.discovery_timeout.count() / 1000) +
                             " s (is `rigloop node rig-sim --rig-id " + options_.rig_id +
                             "` running on the same DDS profile and domain?)");
  }
  // A second live node of the rig id would have announced by now as well: its TRANSIENT_LOCAL
  // rig info comes with the same discovery round. Wait a little while more than one is seen:
  // a node that started at the same time as a rival yields within its own check.
  if (!Bind(milliseconds(3000))) {
    throw std::runtime_error("the rig node of '" + options_.rig_id + "' left before it could be used");
  }
  // A claim that is ending (its campaign's final status is on its way to the node) is released
  // within a poll of the node: give it that long before refusing.
  const auto release_by = Clock::now() + milliseconds(1500);
  while (Clock::now() < release_by && !StopRequested()) {
    try {
      RefuseIfBusy(options_.campaign_id);
      break;
    } catch (const std::runtime_error&) {
      std::this_thread::sleep_for(milliseconds(50));
      UpdateNodes();
    }
  }
  RefuseIfBusy(options_.campaign_id);
  const auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
  dds::detail::PollUntil([this] { return endpoints_->RigPresent(); },
                         std::max(left, milliseconds(1000)));
  log_->info("rig '{}' ({}) at {} Hz, stroke +/-{} m, velocity {} m/s, node {}", info_.rig_id,
             info_.kind, info_.sample_rate_hz, info_.limits.stroke_m, info_.limits.velocity_m_s,
             NodeName(info_));
}

DdsRigPort::~DdsRigPort() = default;

void DdsRigPort::RefuseIfBusy(const std::string& campaign_id) {
  const auto node = nodes_.find(info_.node_id);
  if (node == nodes_.end()) return;
  const std::string& holder = node->second.info.serving_campaign_id;
  if (!holder.empty() && !campaign_id.empty() && holder != campaign_id) {
    throw std::runtime_error("rig '" + options_.rig_id + "' is serving campaign " + holder +
                             " (node " + NodeName(info_) +
                             "): one campaign per rig at a time; wait for it to end");
  }
}

ResponseRecord DdsRigPort::Play(const DriveRecord& drive) {
  const double duration_s =
      static_cast<double>(drive.samples_per_channel()) / drive.sample_rate_hz;
  const auto timeout =
      options_.response_timeout_base +
      milliseconds(static_cast<long>(options_.response_timeout_factor * duration_s * 1000.0));

  for (int send = 0; send < options_.max_sends; ++send) {
    if (send > 0) {
      ++resends_;
      log_->warn("re-sending drive {} of campaign {} (attempt {} of {})", drive.iteration,
                 drive.campaign_id, send + 1, options_.max_sends);
    }
    if (!dds::detail::PollUntil([this] { return endpoints_->RigPresent() || StopRequested(); },
                                options_.reconnect_timeout) ||
        !Bind(options_.reconnect_timeout)) {
      log_->warn("rig '{}' is not there; still waiting", options_.rig_id);
      continue;
    }
    if (StopRequested()) break;
    RefuseIfBusy(drive.campaign_id);
    DriveRecord addressed = drive;
    addressed.node_id = info_.node_id;  // only the bound node plays it
    const msg::DriveFile message = ToMessage(addressed);
    const std::uint64_t checksum = message.checksum();
    endpoints_->RigChanged();  // what happened before this send does not matter
    endpoints_->drives.Write(message);

    const auto deadline = Clock::now() + timeout;
    bool rig_lost = false;
    while (Clock::now() < deadline && !StopRequested()) {
      auto taken = endpoints_->responses.TakeWithWriter(milliseconds(200));
      if (!taken) {
        const bool nodes_changed = UpdateNodes();
        if (nodes_changed || endpoints_->RigChanged() || !endpoints_->RigPresent()) {
          log_->warn("rig node of '{}' lost or restarted while it played drive {}",
                     options_.rig_id, drive.iteration);
          rig_lost = true;
          break;
        }
        continue;
      }
      const msg::Response* sample = &taken->first;
      const std::string from = dds::NodeId(taken->second.guidPrefix);
      if (sample->rig_id() != drive.rig_id || sample->campaign_id() != drive.campaign_id ||
          sample->iteration() != drive.iteration || sample->drive_checksum() != checksum ||
          from != info_.node_id) {
        ++ignored_;
        log_->info("ignored a stale or foreign response (rig {}, campaign {}, iteration {}, node {})",
                   sample->rig_id(), sample->campaign_id(), sample->iteration(), from);
        continue;
      }
      try {
        ResponseRecord response = FromMessage(*sample);
        response.node_id = from;
        if (response.rejected) {
          // Refused because the rig serves another campaign? Its claim is in its rig info,
          // announced before it answered.
          UpdateNodes();
          RefuseIfBusy(drive.campaign_id);
        }
        const Eigen::Index answered = response.channel_names.empty()
                                          ? response.displacement_m.size()
                                          : response.channels.rows();
        if (!response.rejected && answered != drive.samples_per_channel()) {
          throw MessageRejected("response has " + std::to_string(answered) +
                                " samples for a drive of " +
                                std::to_string(drive.samples_per_channel()));
        }
        return response;
      } catch (const MessageRejected& e) {
        ++ignored_;
        log_->warn("ignored a response that failed verification: {}", e.what());
      }
    }
    if (StopRequested()) break;
    if (!rig_lost) {
      log_->warn("no response to drive {} within {} s", drive.iteration, timeout.count() / 1000);
    }
  }
  if (StopRequested()) throw std::runtime_error("stopped while waiting for the rig");
  throw std::runtime_error("rig '" + options_.rig_id + "' gave no verified response to drive " +
                           std::to_string(drive.iteration) + " after " +
                           std::to_string(options_.max_sends) + " sends");
}

}  // namespace rigloop::services
