#include "correction/multi_channel_signals.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rigloop::correction {

std::string JoinNames(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += ", ";
    out += names[i];
  }
  return out;
}

void RequireChannelColumns(const Eigen::Ref<const Eigen::MatrixXd>& signal,
                           const std::vector<std::string>& names, const std::string& what) {
  if (signal.cols() != static_cast<Eigen::Index>(names.size())) {
    throw std::invalid_argument(what + " has " + std::to_string(signal.cols()) +
                                " columns, expected " + std::to_string(names.size()) + " (" +
                                JoinNames(names) + ")");
  }
  if (signal.rows() == 0) throw std::invalid_argument(what + " has no samples");
}

void RequireFiniteChannels(const Eigen::Ref<const Eigen::MatrixXd>& signal,
                           const std::vector<std::string>& names, const std::string& what) {
  for (Eigen::Index c = 0; c < signal.cols(); ++c) {
    for (Eigen::Index i = 0; i < signal.rows(); ++i) {
      if (!std::isfinite(signal(i, c))) {
        throw std::invalid_argument(what + ": channel '" + names[static_cast<std::size_t>(c)] +
                                    "' holds NaN or inf at sample " + std::to_string(i));
      }
    }
  }
}

double ChannelMetrics::WorstPercent() const {
  double worst = 0.0;
  for (double e : rel_rms_error_percent) worst = std::max(worst, e);
  return worst;
}

ChannelMetrics ComputeChannelMetrics(const Eigen::Ref<const Eigen::MatrixXd>& reference,
                                     const Eigen::Ref<const Eigen::MatrixXd>& response,
                                     const Eigen::Ref<const Eigen::MatrixXd>& drive,
                                     const EvaluationWindow& window,
                                     const std::vector<std::string>& controlled_names) {
  if (reference.rows() != response.rows() || reference.cols() != response.cols() ||
      drive.rows() != reference.rows()) {
    throw std::invalid_argument("channel metrics: reference, response and drive differ in shape");
  }
  if (reference.cols() != static_cast<Eigen::Index>(controlled_names.size())) {
    throw std::invalid_argument("channel metrics: one name per controlled channel needed");
  }
  if (window.begin < 0 || window.end > reference.rows() || window.size() <= 0) {
    throw std::invalid_argument("channel metrics: the evaluation window lies outside the record");
  }
  ChannelMetrics m;
  for (Eigen::Index c = 0; c < reference.cols(); ++c) {
    const auto r = reference.col(c).segment(window.begin, window.size());
    const auto y = response.col(c).segment(window.begin, window.size());
    const double norm_r = r.norm();
    if (!(norm_r > 0)) {
      throw std::invalid_argument("channel metrics: the reference of channel '" +
                                  controlled_names[static_cast<std::size_t>(c)] +
                                  "' is zero over the evaluation window");
    }
    m.rel_rms_error_percent.push_back(100.0 * (r - y).norm() / norm_r);
    m.peak_error.push_back((r - y).cwiseAbs().maxCoeff());
  }
  for (Eigen::Index c = 0; c < drive.cols(); ++c) {
    m.drive_peak_m.push_back(drive.col(c).cwiseAbs().maxCoeff());
  }
  return m;
}

}  // namespace rigloop::correction
