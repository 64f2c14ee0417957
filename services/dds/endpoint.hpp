// Typed DDS writer and reader over one topic of the process graph. QoS comes from the named
// profile in config/dds/qos.xml; this layer adds wait-for-match, take-with-timeout and the
// liveliness count that nodes use to detect a peer that died.
#pragma once

#include <algorithm>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <fastdds/dds/core/status/LivelinessChangedStatus.hpp>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "services/dds/checked_type.hpp"
#include "services/dds/participant.hpp"

namespace rigloop::services::dds {

using Milliseconds = std::chrono::milliseconds;

namespace detail {

// Polls `ready` every few milliseconds until it holds or `timeout` passes.
template <class Predicate>
bool PollUntil(Predicate ready, Milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!ready()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(Milliseconds(5));
  }
  return true;
}

}  // namespace detail

// A node's name on the domain: its participant's GUID prefix in hex (new on every start). Every
// entity of the node shares it, so a sample's writer names the node that wrote it.
inline std::string NodeId(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string text;
  for (const auto octet : prefix.value) {
    text += kHex[octet >> 4];
    text += kHex[octet & 0x0f];
  }
  return text;
}

// What happened to one matched writer (see Reader::WatchWriters).
struct WriterEvent {
  enum Kind { kAlive, kNotAlive, kUnmatched };
  eprosima::fastrtps::rtps::GUID_t writer;
  Kind kind;
};

namespace detail {

// Records liveliness and matching changes one writer at a time: the polled statuses only keep
// the last writer that changed.
class WriterWatch final : public eprosima::fastdds::dds::DataReaderListener {
 public:
  void on_liveliness_changed(eprosima::fastdds::dds::DataReader*,
                             const eprosima::fastdds::dds::LivelinessChangedStatus& status) override {
    if (status.alive_count_change > 0) Add(status.last_publication_handle, WriterEvent::kAlive);
    if (status.not_alive_count_change > 0) {
      Add(status.last_publication_handle, WriterEvent::kNotAlive);
    }
  }
  void on_subscription_matched(eprosima::fastdds::dds::DataReader*,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& status) override {
    if (status.current_count_change < 0) {
      Add(status.last_publication_handle, WriterEvent::kUnmatched);
    }
  }
  std::vector<WriterEvent> Take() {
    std::lock_guard<std::mutex> lock(mutex_);
    return std::exchange(events_, {});
  }

 private:
  void Add(const eprosima::fastrtps::rtps::InstanceHandle_t& handle, WriterEvent::Kind kind) {
    std::lock_guard<std::mutex> lock(mutex_);
    events_.push_back(WriterEvent{eprosima::fastrtps::rtps::iHandle2GUID(handle), kind});
  }
  std::mutex mutex_;
  std::vector<WriterEvent> events_;
};

inline eprosima::fastrtps::Duration_t ToDuration(Milliseconds ms) {
  const auto count = ms.count() < 0 ? 0 : ms.count();
  return eprosima::fastrtps::Duration_t(static_cast<int32_t>(count / 1000),
                                        static_cast<uint32_t>((count % 1000) * 1000000));
}

}  // namespace detail

// Msg: the fastddsgen type; PubSub: its generated PubSubType (registered as CheckedType<PubSub>).
template <class Msg, class PubSub>
class Writer {
 public:
  // @throws std::runtime_error if the topic or the writer cannot be created (e.g. an unknown
  //         QoS profile name).
  Writer(Participant& participant, const std::string& topic_name, const std::string& qos_profile)
      : participant_(participant) {
    eprosima::fastdds::dds::TypeSupport type(new CheckedType<PubSub>());
    auto* topic = participant.GetTopic(topic_name, type);
    writer_ = participant.publisher()->create_datawriter_with_profile(topic, qos_profile);
    if (writer_ == nullptr) {
      throw std::runtime_error("cannot create DDS writer on " + topic_name + " with QoS profile " +
                               qos_profile);
    }
  }
  ~Writer() { participant_.publisher()->delete_datawriter(writer_); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Number of readers currently matched.
  int matched() const {
    eprosima::fastdds::dds::PublicationMatchedStatus status;
    writer_->get_publication_matched_status(status);
    return status.current_count;
  }

  // Readers matched since the writer was created (grows when a peer restarts).
  int total_matched() const {
    eprosima::fastdds::dds::PublicationMatchedStatus status;
    writer_->get_publication_matched_status(status);
    return status.total_count;
  }

  // True once at least `count` readers are matched, false after `timeout`.
  bool WaitForMatch(Milliseconds timeout, int count = 1) const {
    return detail::PollUntil([&] { return matched() >= count; }, timeout);
  }

  // Publishes one sample (synchronously, as the QoS profile says).
  // @throws std::runtime_error if the write fails, e.g. the history stayed full for the
  //         profile's max_blocking_time.
  void Write(const Msg& message) {
    if (!writer_->write(const_cast<Msg*>(&message))) {
      throw std::runtime_error("DDS write failed on " + writer_->get_topic()->get_name());
    }
  }

  // Blocks until every matched reader acknowledged what was written, or `timeout`.
  bool WaitForAcknowledgments(Milliseconds timeout) {
    return writer_->wait_for_acknowledgments(detail::ToDuration(timeout)) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }

 private:
  Participant& participant_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

template <class Msg, class PubSub>
class Reader {
 public:
  // @throws std::runtime_error if the topic or the reader cannot be created.
  Reader(Participant& participant, const std::string& topic_name, const std::string& qos_profile)
      : participant_(participant) {
    eprosima::fastdds::dds::TypeSupport type(new CheckedType<PubSub>());
    auto* topic = participant.GetTopic(topic_name, type);
    reader_ = participant.subscriber()->create_datareader_with_profile(topic, qos_profile);
    if (reader_ == nullptr) {
      throw std::runtime_error("cannot create DDS reader on " + topic_name + " with QoS profile " +
                               qos_profile);
    }
  }
  ~Reader() {
    if (watch_) reader_->set_listener(nullptr);
    participant_.subscriber()->delete_datareader(reader_);
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  // Number of writers currently matched.
  int matched() const {
    eprosima::fastdds::dds::SubscriptionMatchedStatus status;
    reader_->get_subscription_matched_status(status);
    return status.current_count;
  }

  // Matched writers whose liveliness is asserted: drops when a peer process dies. Careful:
  // Fast DDS 2.9 never reports a writer alive to a reader created after that writer was already
  // alive for the same participant (a corrector's second campaign; dds_liveliness_test): for
  // presence use present_writers().
  int alive_writers() const { return LivelinessStatus().alive_count; }

  // Matched writers not known to have lost their liveliness: the peers that are there. A writer
  // whose process died drops out when its lease ends (not alive) or, for a reader that never
  // saw it alive, when its participant's lease ends (unmatched).
  int present_writers() const { return matched() - LivelinessStatus().not_alive_count; }

  bool WaitForMatch(Milliseconds timeout, int count = 1) const {
    return detail::PollUntil([&] { return matched() >= count; }, timeout);
  }

  // Writers that lost their liveliness since the previous call (a peer process died).
  int WritersLostSinceLastCheck() {
    LivelinessStatus();
    const int lost = lost_since_check_;
    lost_since_check_ = 0;
    return lost;
  }

  // From now on, records what happens to each matched writer (WriterEvents). The listener
  // consumes the liveliness status changes: do not use WritersLostSinceLastCheck as well.
  void WatchWriters() {
    if (watch_) return;
    watch_ = std::make_unique<detail::WriterWatch>();
    eprosima::fastdds::dds::StatusMask mask = eprosima::fastdds::dds::StatusMask::liveliness_changed();
    mask << eprosima::fastdds::dds::StatusMask::subscription_matched();
    reader_->set_listener(watch_.get(), mask);
  }

  // Writer events since the previous call, in order (after WatchWriters; empty before).
  std::vector<WriterEvent> WriterEvents() {
    return watch_ ? watch_->Take() : std::vector<WriterEvent>{};
  }

  // Takes the next valid sample, waiting up to `timeout` for one; nullopt on timeout.
  std::optional<Msg> Take(Milliseconds timeout) {
    auto taken = TakeWithWriter(timeout);
    if (!taken) return std::nullopt;
    return std::move(taken->first);
  }

  // As Take, with the GUID of the writer that wrote the sample.
  std::optional<std::pair<Msg, eprosima::fastrtps::rtps::GUID_t>> TakeWithWriter(
      Milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      Msg message;
      eprosima::fastdds::dds::SampleInfo info;
      while (reader_->take_next_sample(&message, &info) ==
             eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) {
          return std::make_pair(std::move(message),
                                eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle));
        }
      }
      const auto left = std::chrono::duration_cast<Milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      // Wake at least every 100 ms so callers polling a stop flag stay responsive.
      reader_->wait_for_unread_message(detail::ToDuration(std::min(left, Milliseconds(100))));
    }
  }

 private:
  // The status, with its lost-liveliness change kept for WritersLostSinceLastCheck: reading the
  // status clears the change counters, whoever reads it.
  eprosima::fastdds::dds::LivelinessChangedStatus LivelinessStatus() const {
    eprosima::fastdds::dds::LivelinessChangedStatus status;
    reader_->get_liveliness_changed_status(status);
    if (status.not_alive_count_change > 0) lost_since_check_ += status.not_alive_count_change;
    return status;
  }

  Participant& participant_;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  mutable int lost_since_check_ = 0;
  std::unique_ptr<detail::WriterWatch> watch_;
};

}  // namespace rigloop::services::dds
