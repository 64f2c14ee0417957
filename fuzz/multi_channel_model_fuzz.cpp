// libFuzzer target: ParseMultiChannelModel, the model.json of a multi-channel campaign that
// `rigloop campaign --model FILE` and `--resume DIR` read on a road simulator (a file that may
// be damaged, hand-edited or copied from elsewhere). Any input must give a model or throw
// std::invalid_argument; a model parsed is written again and must read back to the same text,
// and its G, evaluated as the inverse evaluates it, must be finite.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <numbers>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include "services/campaign/multi_channel_model_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  using namespace rigloop::services;
  MultiChannelModel model;
  try {
    model = ParseMultiChannelModel(text, "fuzz");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const std::string written = MultiChannelModelJson(model);
  if (MultiChannelModelJson(ParseMultiChannelModel(written, "rewritten")) != written) std::abort();
  const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(33, 0.0, std::numbers::pi);
  for (const Eigen::MatrixXcd& g : model.Response()(omega)) {
    if (!g.allFinite()) std::abort();
  }
  if (model.method == MultiChannelMethod::kFrf) (void)model.Weight(0.8)(omega);
  return 0;
}
