// An input/output data set for system identification: N samples of nu inputs and ny outputs at
// a constant sample period, with channel names. Immutable; every transformation returns a copy.
//
// Shapes: inputs() is N x nu, outputs() is N x ny (column j is channel j, row t is sample t).
// Units: ts() is the sample period in seconds; the signals keep whatever units they came in.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace rigloop::core {

// How to remove a trend before identification.
//   kNone:   x(t) unchanged;
//   kMean:   x(t) - mean(x);
//   kLinear: x(t) - (c0 + c1 t), the least-squares straight line through x.
enum class Detrend { kNone, kMean, kLinear };

std::string ToString(Detrend detrend);
// @throws std::invalid_argument naming `text` unless it is "none", "mean" or "linear".
Detrend DetrendFromString(std::string_view text);

// A half-open sample range [begin, end), 0-based.
struct SampleRange {
  Eigen::Index begin = 0;
  Eigen::Index end = 0;
  Eigen::Index size() const { return end - begin; }
};

// Parses "A:B" (0-based, half-open) into a range. An empty B ("A:") means "to the end", given
// as `samples`. @throws std::invalid_argument naming `text` if it is malformed, if A >= B, or if
// B > samples.
SampleRange ParseSampleRange(std::string_view text, Eigen::Index samples);

class IoData {
 public:
  // @pre inputs.rows() == outputs.rows() >= 1, ts > 0 and finite, every sample finite, and the
  //      name lists empty (then "u1".., "y1".. are used) or of length nu / ny.
  // @throws std::invalid_argument naming the channel and sample index of a NaN or inf, or the
  //         mismatched sizes.
  IoData(Eigen::MatrixXd inputs, Eigen::MatrixXd outputs, double ts = 1.0,
         std::vector<std::string> input_names = {}, std::vector<std::string> output_names = {});

  // SISO convenience: u and y as vectors of equal length.
  static IoData Siso(const Eigen::VectorXd& u, const Eigen::VectorXd& y, double ts = 1.0,
                     std::string input_name = "u", std::string output_name = "y");

  Eigen::Index samples() const { return outputs_.rows(); }
  Eigen::Index nu() const { return inputs_.cols(); }
  Eigen::Index ny() const { return outputs_.cols(); }
  double ts() const { return ts_; }
  const Eigen::MatrixXd& inputs() const { return inputs_; }
  const Eigen::MatrixXd& outputs() const { return outputs_; }
  // Column views; @pre 0 <= channel < nu (resp. ny).
  Eigen::VectorXd input(Eigen::Index channel) const { return inputs_.col(channel); }
  Eigen::VectorXd output(Eigen::Index channel) const { return outputs_.col(channel); }
  const std::vector<std::string>& input_names() const { return input_names_; }
  const std::vector<std::string>& output_names() const { return output_names_; }

  // The samples [range.begin, range.end). @throws std::invalid_argument if the range is empty
  // or does not lie inside [0, samples()).
  IoData Range(SampleRange range) const;
  IoData Range(Eigen::Index begin, Eigen::Index end) const { return Range({begin, end}); }

  // Every channel detrended independently (see Detrend).
  IoData Detrended(Detrend detrend) const;

  // Names of channels whose samples are all equal to within 1e-12 of their scale (a signal that
  // carries no information about the dynamics).
  std::vector<std::string> ConstantInputs() const;
  std::vector<std::string> ConstantOutputs() const;

  // @throws std::invalid_argument naming the first constant input or output channel.
  void RequireExcitation() const;

 private:
  Eigen::MatrixXd inputs_;
  Eigen::MatrixXd outputs_;
  double ts_;
  std::vector<std::string> input_names_;
  std::vector<std::string> output_names_;
};

// x with its trend removed (see Detrend); x is one signal, any length >= 1.
Eigen::VectorXd DetrendSignal(const Eigen::VectorXd& x, Detrend detrend);

}  // namespace rigloop::core
