// The shared vocabulary of multi-channel correction (docs/correction.md, "Several channels"):
// signals are matrices with one row per sample and one column per channel, drives N x n_d
// (actuator displacement commands, m) and responses N x n_r (each channel in its SI unit: m, N,
// m/s^2); a drive channel carries its actuator's limits; a matrix model G(e^{j omega}) is one
// n_r x n_d matrix per frequency. The checks here give the one-line refusals that name the
// channel. It knows no rig (correction/ does not depend on rig_sim).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/rig_limits.hpp"
#include "correction/error_metrics.hpp"

namespace rigloop::correction {

// One actuator as the correction sees it: its name and the limits no drive of it may exceed.
struct DriveChannelLimits {
  std::string name;
  core::RigLimits limits;
};

// G(e^{j omega}) at the given normalised frequencies (rad/sample, 0 .. pi): one n_r x n_d matrix
// per frequency (core::StateSpaceModel::FrequencyResponse has this shape, FrequencyResponseFn is
// its 1 x 1 case).
using MatrixResponseFn =
    std::function<std::vector<Eigen::MatrixXcd>(const Eigen::VectorXd& omega_rad_per_sample)>;

// "a, b, c".
std::string JoinNames(const std::vector<std::string>& names);

// @throws std::invalid_argument "<what> has <c> columns, expected <n> (<names>)" when the column
//         count differs from names.size(), or "<what> has no samples".
void RequireChannelColumns(const Eigen::Ref<const Eigen::MatrixXd>& signal,
                           const std::vector<std::string>& names, const std::string& what);
// @throws std::invalid_argument "<what>: channel '<name>' holds NaN or inf at sample <i>".
// @pre signal.cols() == names.size().
void RequireFiniteChannels(const Eigen::Ref<const Eigen::MatrixXd>& signal,
                           const std::vector<std::string>& names, const std::string& what);

// The tracking-error metrics of one replay per channel (error_metrics.hpp's per column):
// e_rel,i = 100 ||r_i - y_i|| / ||r_i|| and the peak error over the window, per controlled channel;
// the drive peak max |u_j| over the whole record, per drive channel.
struct ChannelMetrics {
  std::vector<double> rel_rms_error_percent;  // n_r
  std::vector<double> peak_error;             // n_r, in each channel's unit
  std::vector<double> drive_peak_m;           // n_d
  // The number the session decides on: the largest e_rel,i (docs/correction.md, "Several
  // channels": converged means every channel within tolerance).
  double WorstPercent() const;
};

// @throws std::invalid_argument if r and y differ in shape, u in rows, the window lies outside
//         the record or is empty, or some ||r_i|| over the window is 0 (naming the channel).
ChannelMetrics ComputeChannelMetrics(const Eigen::Ref<const Eigen::MatrixXd>& reference,
                                     const Eigen::Ref<const Eigen::MatrixXd>& response,
                                     const Eigen::Ref<const Eigen::MatrixXd>& drive,
                                     const EvaluationWindow& window,
                                     const std::vector<std::string>& controlled_names);

}  // namespace rigloop::correction
