#include "core/io_data.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace rigloop::core {
namespace {

std::vector<std::string> DefaultNames(const char* prefix, Eigen::Index count) {
  std::vector<std::string> names;
  for (Eigen::Index i = 0; i < count; ++i) names.push_back(prefix + std::to_string(i + 1));
  return names;
}

void RequireFinite(const Eigen::MatrixXd& m, const std::vector<std::string>& names,
                   const char* kind) {
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    for (Eigen::Index t = 0; t < m.rows(); ++t) {
      if (!std::isfinite(m(t, j))) {
        throw std::invalid_argument(std::string(kind) + " '" + names[j] + "' has a " +
                                    (std::isnan(m(t, j)) ? "NaN" : "non-finite value") +
                                    " at sample " + std::to_string(t));
      }
    }
  }
}

bool IsConstant(const Eigen::VectorXd& x) {
  if (x.size() < 2) return true;
  const double scale = std::max(x.cwiseAbs().maxCoeff(), 1e-300);
  return (x.maxCoeff() - x.minCoeff()) <= 1e-12 * scale;
}

std::vector<std::string> ConstantChannels(const Eigen::MatrixXd& m,
                                          const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    if (IsConstant(m.col(j))) out.push_back(names[j]);
  }
  return out;
}

Eigen::Index ParseIndex(std::string_view text, std::string_view whole) {
  Eigen::Index value = 0;
  const auto* first = text.data();
  const auto* last = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(first, last, value);
  if (text.empty() || ec != std::errc() || ptr != last || value < 0) {
    throw std::invalid_argument("malformed sample range '" + std::string(whole) +
                                "' (expected A:B with 0 <= A < B)");
  }
  return value;
}

}  // namespace

std::string ToString(Detrend detrend) {
  switch (detrend) {
    case Detrend::kNone:
      return "none";
    case Detrend::kMean:
      return "mean";
    case Detrend::kLinear:
      return "linear";
  }
  return "none";
}

Detrend DetrendFromString(std::string_view text) {
  if (text == "none") return Detrend::kNone;
  if (text == "mean") return Detrend::kMean;
  if (text == "linear") return Detrend::kLinear;
  throw std::invalid_argument("unknown detrend '" + std::string(text) +
                              "' (expected none, mean or linear)");
}

SampleRange ParseSampleRange(std::string_view text, Eigen::Index samples) {
  const auto colon = text.find(':');
  if (colon == std::string_view::npos) {
    throw std::invalid_argument("malformed sample range '" + std::string(text) +
                                "' (expected A:B with 0 <= A < B)");
  }
  SampleRange range;
  range.begin = ParseIndex(text.substr(0, colon), text);
  const std::string_view end_text = text.substr(colon + 1);
  range.end = end_text.empty() ? samples : ParseIndex(end_text, text);
  if (range.begin >= range.end) {
    throw std::invalid_argument("empty sample range '" + std::string(text) + "' (need A < B)");
  }
  if (range.end > samples) {
    throw std::invalid_argument("sample range '" + std::string(text) + "' exceeds the " +
                                std::to_string(samples) + " samples of the data");
  }
  return range;
}

IoData::IoData(Eigen::MatrixXd inputs, Eigen::MatrixXd outputs, double ts,
               std::vector<std::string> input_names, std::vector<std::string> output_names)
    : inputs_(std::move(inputs)),
      outputs_(std::move(outputs)),
      ts_(ts),
      input_names_(std::move(input_names)),
      output_names_(std::move(output_names)) {
  if (outputs_.rows() < 1 || outputs_.cols() < 1) {
    throw std::invalid_argument("data set has no samples or no output channel");
  }
  if (inputs_.rows() != outputs_.rows()) {
    throw std::invalid_argument("inputs have " + std::to_string(inputs_.rows()) +
                                " samples but outputs have " + std::to_string(outputs_.rows()));
  }
  if (!(ts_ > 0.0) || !std::isfinite(ts_)) {
    throw std::invalid_argument("sample period must be positive and finite, got " +
                                std::to_string(ts_));
  }
  if (input_names_.empty()) input_names_ = DefaultNames("u", inputs_.cols());
  if (output_names_.empty()) output_names_ = DefaultNames("y", outputs_.cols());
  if (static_cast<Eigen::Index>(input_names_.size()) != inputs_.cols() ||
      static_cast<Eigen::Index>(output_names_.size()) != outputs_.cols()) {
    throw std::invalid_argument("channel name count does not match the channel count");
  }
  RequireFinite(inputs_, input_names_, "input");
  RequireFinite(outputs_, output_names_, "output");
}

IoData IoData::Siso(const Eigen::VectorXd& u, const Eigen::VectorXd& y, double ts,
                    std::string input_name, std::string output_name) {
  return IoData(u, y, ts, {std::move(input_name)}, {std::move(output_name)});
}

IoData IoData::Range(SampleRange range) const {
  if (range.begin < 0 || range.end > samples() || range.begin >= range.end) {
    throw std::invalid_argument("sample range " + std::to_string(range.begin) + ":" +
                                std::to_string(range.end) + " is empty or outside the " +
                                std::to_string(samples()) + " samples of the data");
  }
  return IoData(inputs_.middleRows(range.begin, range.size()),
                outputs_.middleRows(range.begin, range.size()), ts_, input_names_,
                output_names_);
}

Eigen::VectorXd DetrendSignal(const Eigen::VectorXd& x, Detrend detrend) {
  const Eigen::Index n = x.size();
  if (detrend == Detrend::kNone || n == 0) return x;
  if (detrend == Detrend::kMean || n < 2) return x.array() - x.mean();
  // Least-squares line on centred time for conditioning: x ~ m + s (t - tbar).
  const double tbar = 0.5 * static_cast<double>(n - 1);
  const Eigen::ArrayXd t = Eigen::ArrayXd::LinSpaced(n, 0.0, static_cast<double>(n - 1)) - tbar;
  const double mean = x.mean();
  const double slope = (t * (x.array() - mean)).sum() / (t * t).sum();
  return (x.array() - mean - slope * t).matrix();
}

IoData IoData::Detrended(Detrend detrend) const {
  Eigen::MatrixXd u = inputs_;
  Eigen::MatrixXd y = outputs_;
  for (Eigen::Index j = 0; j < u.cols(); ++j) u.col(j) = DetrendSignal(u.col(j), detrend);
  for (Eigen::Index j = 0; j < y.cols(); ++j) y.col(j) = DetrendSignal(y.col(j), detrend);
  return IoData(std::move(u), std::move(y), ts_, input_names_, output_names_);
}

std::vector<std::string> IoData::ConstantInputs() const {
  return ConstantChannels(inputs_, input_names_);
}
std::vector<std::string> IoData::ConstantOutputs() const {
  return ConstantChannels(outputs_, output_names_);
}

void IoData::RequireExcitation() const {
  const auto inputs = ConstantInputs();
  if (!inputs.empty()) {
    throw std::invalid_argument("input '" + inputs.front() +
                                "' is constant: it carries no information about the dynamics");
  }
  const auto outputs = ConstantOutputs();
  if (!outputs.empty()) {
    throw std::invalid_argument("output '" + outputs.front() + "' is constant");
  }
}

}  // namespace rigloop::core
