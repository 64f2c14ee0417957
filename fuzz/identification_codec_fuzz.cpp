// libFuzzer target: the identification request and model update messages
// (services/messages/identification_codec): CDR deserialisation of the generated types,
// FromMessage, and for a model update the step the corrector takes next, rebuilding G from each
// model's coefficients (ModelFrequencyResponse) and evaluating it on a few frequencies.
// FromMessage must give a record or throw MessageRejected; rebuilding G must work or throw
// std::invalid_argument.
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>

#include <Eigen/Core>

#include "core/checksum.hpp"
#include "fuzz/cdr_input.hpp"
#include "services/messages/identification_codec.hpp"

namespace {

using namespace rigloop;

void Request(const fuzz::CdrInput& in) {
  msg::IdentificationRequest message;
  if (!fuzz::Deserialize<msg::IdentificationRequestPubSub>(in, &message)) return;
  if (in.repair_lengths()) {
    message.output().resize(message.input().size());
    message.samples(message.input().size());
  }
  if (in.repair_checksum()) {
    std::vector<double> both(message.input());
    both.insert(both.end(), message.output().begin(), message.output().end());
    message.checksum(core::SampleChecksum(std::span<const double>(both.data(), both.size())));
  }
  try {
    const services::IdentificationJob job = services::FromMessage(message);
    if (static_cast<std::size_t>(job.input.size()) != message.samples()) __builtin_trap();
  } catch (const services::MessageRejected&) {
  }
}

void Update(const fuzz::CdrInput& in) {
  msg::ModelUpdate message;
  if (!fuzz::Deserialize<msg::ModelUpdatePubSub>(in, &message)) return;
  try {
    const services::IdentificationOutcome outcome = services::FromMessage(message);
    const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(4, 0.0, 3.0);
    for (const services::CandidateResult& model : outcome.models) {
      try {
        const correction::FrequencyResponseFn g = services::ModelFrequencyResponse(model.coefficients);
        (void)g(omega);
      } catch (const std::invalid_argument&) {
      }
    }
  } catch (const services::MessageRejected&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fuzz::CdrInput in = fuzz::Split(data, size);
  if (in.type() % 2 == 0) {
    Request(in);
  } else {
    Update(in);
  }
  return 0;
}
