// The identifier node's Stop() ends a fit under way (it only ended Run()'s loop: a node asked to
// stop during a long fit waited for the fit's end, and a composed graph could not be stopped
// while its identifier fitted). The node runs in this process on the loopback profile (domain
// 226 belongs to this file) and gets one request whose fit takes minutes: an ARX least squares
// of 800 parameters on 100,000 samples, 98 blocks of 1024 rows (each a QR of about 1824 x 801,
// some 2e9 flops). Stopped once the fit has begun, the node must leave Run() within one block
// or so, and answer nothing. Data: seeded white input through a first-order system plus noise.
#include <atomic>
#include <chrono>
#include <mutex>
#include <random>
#include <string>
#include <string_view>
#include <thread>

#include <gtest/gtest.h>
#include <spdlog/logger.h>
#include <spdlog/sinks/base_sink.h>

#include "services/dds/endpoint.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/identification_codec.hpp"
#include "services/nodes/identifier_node.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// A log sink that notes when the node began a fit and when it says the fit was stopped.
class Watch final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  std::atomic<bool> fitting{false};
  std::atomic<bool> stopped{false};

 protected:
  void sink_it_(const spdlog::details::log_msg& message) override {
    const std::string_view text(message.payload.data(), message.payload.size());
    if (text.find("fitting") != std::string_view::npos) fitting = true;
    if (text.find("identification stopped") != std::string_view::npos) stopped = true;
  }
  void flush_() override {}
};

IdentificationJob LongJob() {
  const Eigen::Index n = 100000;
  std::mt19937 rng(17);
  std::normal_distribution<double> normal;
  IdentificationJob job;
  job.rig_id = "identifier-node-test";
  job.campaign_id = "stop-in-fit";
  job.request_id = 1;
  job.sample_period_s = 1.0 / 1024.0;
  job.input.resize(n);
  job.output.resize(n);
  double y = 0.0;
  for (Eigen::Index t = 0; t < n; ++t) {
    job.input[t] = normal(rng);
    y = 0.5 * y + (t > 0 ? job.input[t - 1] : 0.0);
    job.output[t] = y + 0.01 * normal(rng);
  }
  job.candidates = {"arx:400,400,1"};
  job.estimation_begin = 0;
  job.estimation_end = n;
  job.validation_begin = 0;
  job.validation_end = n;
  return job;
}

TEST(IdentifierNode, StopEndsAFitUnderWayWithoutAnAnswer) {
  dds::ParticipantOptions options;
  options.profile_file = rigloop::testing::SourcePath("config/dds/loopback.xml");
  options.domain_id = 226;
  options.name = "identifier node test";
  dds::Participant participant(options);
  auto watch = std::make_shared<Watch>();
  auto log = std::make_shared<spdlog::logger>("identifier-test", watch);
  IdentifierNode node(participant, log);
  std::thread serving([&node] { node.Run(); });
  // Stops and joins the node on every way out of the test (a failed ASSERT too).
  struct StopAndJoin {
    IdentifierNode& node;
    std::thread& serving;
    ~StopAndJoin() {
      if (!serving.joinable()) return;
      node.Stop();
      serving.join();
    }
  } stop_and_join{node, serving};

  dds::Writer<msg::IdentificationRequest, msg::IdentificationRequestPubSub> requests(
      participant, dds::kIdentificationRequestTopic.topic,
      dds::kIdentificationRequestTopic.writer_profile);
  dds::Reader<msg::ModelUpdate, msg::ModelUpdatePubSub> models(participant, dds::kModelTopic.topic,
                                                               dds::kModelTopic.reader_profile);
  const auto matched_by = Clock::now() + std::chrono::seconds(30);
  while (requests.matched() == 0 && Clock::now() < matched_by) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_GT(requests.matched(), 0) << "the node's request reader never matched";
  requests.Write(ToMessage(LongJob()));
  const auto fitting_by = Clock::now() + std::chrono::seconds(60);
  while (!watch->fitting && Clock::now() < fitting_by) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  EXPECT_TRUE(watch->fitting) << "the node never began the fit";
  // Well into the fit (its first blocks), then the stop.
  std::this_thread::sleep_for(milliseconds(1000));
  const auto requested = Clock::now();
  node.Stop();
  serving.join();
  const double seconds = std::chrono::duration<double>(Clock::now() - requested).count();
  // One block is about 2e9 flops (about 1-2 s here); 20 s leaves room for a loaded machine and
  // is still far below the fit's minutes.
  EXPECT_LT(seconds, 20.0) << "Run() returned " << seconds << " s after Stop()";
  EXPECT_TRUE(watch->stopped) << "the node did not say the fit was stopped";
  EXPECT_FALSE(models.Take(milliseconds(500)).has_value()) << "a stopped fit was answered";
}

}  // namespace
}  // namespace rigloop::services
