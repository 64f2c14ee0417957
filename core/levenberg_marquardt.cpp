#include "core/levenberg_marquardt.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace rigloop::core {
namespace {

std::string Format(double value) {
  std::ostringstream out;
  out.precision(3);
  out << value;
  return out.str();
}

}  // namespace

std::string ToString(DampingRule rule) {
  switch (rule) {
    case DampingRule::kGainRatio:
      return "gain_ratio";
    case DampingRule::kFixedFactor:
      return "fixed_factor";
  }
  return "gain_ratio";
}

DampingRule DampingRuleFromString(std::string_view text) {
  if (text == "gain_ratio") return DampingRule::kGainRatio;
  if (text == "fixed_factor") return DampingRule::kFixedFactor;
  throw std::invalid_argument("unknown damping rule '" + std::string(text) +
                              "' (expected gain_ratio or fixed_factor)");
}

std::string ToString(IterationUnit unit) {
  switch (unit) {
    case IterationUnit::kTrialStep:
      return "trial_step";
    case IterationUnit::kLinearization:
      return "linearization";
  }
  return "trial_step";
}

IterationUnit IterationUnitFromString(std::string_view text) {
  if (text == "trial_step") return IterationUnit::kTrialStep;
  if (text == "linearization") return IterationUnit::kLinearization;
  throw std::invalid_argument("unknown iteration unit '" + std::string(text) +
                              "' (expected trial_step or linearization)");
}

std::string ToString(LevenbergMarquardtTermination termination) {
  switch (termination) {
    case LevenbergMarquardtTermination::kFunctionTolerance:
      return "function_tolerance";
    case LevenbergMarquardtTermination::kGradientTolerance:
      return "gradient_tolerance";
    case LevenbergMarquardtTermination::kStepTolerance:
      return "step_tolerance";
    case LevenbergMarquardtTermination::kMaxIterations:
      return "max_iterations";
    case LevenbergMarquardtTermination::kNoProgress:
      return "no_progress";
    case LevenbergMarquardtTermination::kIllConditioned:
      return "ill_conditioned";
    case LevenbergMarquardtTermination::kInvalidStart:
      return "invalid_start";
  }
  return "unknown";
}

EstimationStatus ToEstimationStatus(LevenbergMarquardtTermination termination) {
  switch (termination) {
    case LevenbergMarquardtTermination::kFunctionTolerance:
    case LevenbergMarquardtTermination::kGradientTolerance:
    case LevenbergMarquardtTermination::kStepTolerance:
      return EstimationStatus::kConverged;
    case LevenbergMarquardtTermination::kMaxIterations:
      return EstimationStatus::kMaxIterations;
    case LevenbergMarquardtTermination::kIllConditioned:
      return EstimationStatus::kIllConditioned;
    case LevenbergMarquardtTermination::kNoProgress:
    case LevenbergMarquardtTermination::kInvalidStart:
      return EstimationStatus::kNoProgress;
  }
  return EstimationStatus::kNoProgress;
}

bool LevenbergMarquardtOptions::IsValid(std::string* error) const {
  const auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (max_iterations < 0) {
    return fail("max_iterations " + std::to_string(max_iterations) + " < 0");
  }
  if (!(initial_damping > 0.0 && std::isfinite(initial_damping))) {
    return fail("initial_damping " + Format(initial_damping) + " must be positive and finite");
  }
  if (!(damping_factor > 1.0 && std::isfinite(damping_factor))) {
    return fail("damping_factor " + Format(damping_factor) + " must be finite and > 1");
  }
  if (!(min_damping >= 0.0 && std::isfinite(min_damping))) {
    return fail("min_damping " + Format(min_damping) + " must be finite and >= 0");
  }
  if (!(max_damping > initial_damping && max_damping > min_damping)) {
    return fail("max_damping " + Format(max_damping) +
                " must exceed initial_damping and min_damping");
  }
  if (max_consecutive_rejections < 1) {
    return fail("max_consecutive_rejections " + std::to_string(max_consecutive_rejections) +
                " < 1");
  }
  if (!(min_relative_diagonal >= 0.0 && min_relative_diagonal <= 1.0)) {
    return fail("min_relative_diagonal " + Format(min_relative_diagonal) + " must lie in [0, 1]");
  }
  const auto tolerance = [&](const char* name, double v) {
    return v >= 0.0 && std::isfinite(v)
               ? true
               : fail(std::string(name) + " " + Format(v) + " must be finite and >= 0");
  };
  if (!tolerance("gradient_tolerance", gradient_tolerance) ||
      !tolerance("function_tolerance", function_tolerance) ||
      !tolerance("step_tolerance", step_tolerance) ||
      !tolerance("step_max_decrease", step_max_decrease)) {
    return false;
  }
  if (function_tolerance_repeats < 1) {
    return fail("function_tolerance_repeats " + std::to_string(function_tolerance_repeats) +
                " < 1");
  }
  if (!(min_cost_scale > 0.0 && std::isfinite(min_cost_scale))) {
    return fail("min_cost_scale " + Format(min_cost_scale) + " must be positive and finite");
  }
  return true;
}

void LevenbergMarquardtOptions::Validate() const {
  std::string error;
  if (!IsValid(&error)) throw std::invalid_argument("Levenberg-Marquardt options: " + error);
}

std::string LevenbergMarquardtSummary::BriefReport() const {
  std::ostringstream out;
  out.precision(6);
  out << "Levenberg-Marquardt: " << ToString(termination_type) << " after " << iterations
      << " iterations (" << successful_steps << " accepted, " << unsuccessful_steps
      << " rejected), cost " << initial_cost << " -> " << final_cost;
  if (!message.empty()) out << ": " << message;
  return out.str();
}

LevenbergMarquardtSummary MinimizeLevenbergMarquardt(const LevenbergMarquardtOptions& options,
                                                     LevenbergMarquardtProblem& problem,
                                                     Eigen::VectorXd* x) {
  options.Validate();
  using Termination = LevenbergMarquardtTermination;
  LevenbergMarquardtSummary summary;
  double cost = 0.0;
  if (!problem.Evaluate(*x, &cost)) cost = std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(cost)) {
    summary.termination_type = Termination::kInvalidStart;
    summary.message = "the cost cannot be evaluated at the start";
    summary.initial_cost = summary.final_cost = cost;
    return summary;
  }
  problem.Accept(*x);
  summary.initial_cost = cost;

  const bool per_step = options.iteration_unit == IterationUnit::kTrialStep;
  GaussNewtonModel model;
  Eigen::VectorXd diagonal;  // D
  double max_diagonal = 0.0;
  bool linearized = false;  // model is at *x
  double mu = options.initial_damping;
  double nu = 2.0;
  int rejections_in_a_row = 0;
  int small_decreases_in_a_row = 0;
  // secant_second_order: S, and the gradient and point of the previous linearisation.
  Eigen::MatrixXd second_order;
  Eigen::VectorXd previous_gradient, previous_x;
  bool have_previous = false;
  // S is used only once an accepted step has lowered F by less than this, relative: near the
  // minimum, where Gauss-Newton's linear rate is what is left; far from it the path stays the
  // Gauss-Newton one, so the minimum it reaches does not change.
  constexpr double kSecantPhase = 1e-4;
  double last_relative_decrease = std::numeric_limits<double>::infinity();
  const auto update_second_order = [&]() {
    const Eigen::Index d = model.jtj.rows();
    if (second_order.rows() != d) second_order = Eigen::MatrixXd::Zero(d, d);
    if (have_previous) {
      const Eigen::VectorXd s = *x - previous_x;
      const Eigen::VectorXd y = model.jtr - previous_gradient;
      const Eigen::VectorXd y_sharp = y - model.jtj * s;
      const double ys = y.dot(s);
      if (ys > 0.0) {
        const double s_s_s = s.dot(second_order * s);
        if (s_s_s != 0.0) second_order *= std::min(1.0, std::abs(s.dot(y_sharp)) / std::abs(s_s_s));
        const Eigen::VectorXd w = y_sharp - second_order * s;
        second_order += (w * y.transpose() + y * w.transpose()) / ys -
                        (w.dot(s) / (ys * ys)) * (y * y.transpose());
      }
    }
    previous_gradient = model.jtr;
    previous_x = *x;
    have_previous = true;
  };
  const auto scale_of = [&](double f) { return std::max(std::abs(f), options.min_cost_scale); };
  const auto stop = [&](Termination type, std::string message) {
    summary.termination_type = type;
    summary.message = std::move(message);
    summary.converged = type == Termination::kFunctionTolerance ||
                        type == Termination::kGradientTolerance ||
                        type == Termination::kStepTolerance;
  };
  const auto linearize = [&]() {
    problem.Linearize(*x, &model);
    linearized = true;
    summary.parameters = model.jtj.rows();
    const double largest = model.jtj.rows() > 0 ? model.jtj.diagonal().maxCoeff() : 0.0;
    const double floor =
        std::max(options.min_relative_diagonal * std::max(largest, 1e-300), 1e-300);
    diagonal = model.jtj.diagonal().cwiseMax(floor);
    max_diagonal = std::max(largest, 1e-300);  // = max_i D_ii
    return model.jtj.allFinite() && model.jtr.allFinite();
  };

  for (;;) {
    ThrowIfStopped(options.stop);
    // A rejected step retries from the same linearisation, within the same kLinearization
    // iteration.
    if ((per_step || !linearized) && summary.iterations >= options.max_iterations) {
      stop(Termination::kMaxIterations, "iteration limit reached");
      break;
    }
    if (!linearized) {
      if (!linearize()) {
        stop(Termination::kIllConditioned, "the Gauss-Newton model is not finite");
        break;
      }
      if (options.secant_second_order) update_second_order();
      if (options.gradient_tolerance > 0.0) {
        const Eigen::Index d = model.jtj.rows();
        const Eigen::LDLT<Eigen::MatrixXd> gn(model.jtj + 1e-14 * max_diagonal *
                                                              Eigen::MatrixXd::Identity(d, d));
        const double decrement = model.scale * model.jtr.dot(gn.solve(model.jtr));
        if (gn.info() == Eigen::Success && decrement >= 0.0 &&
            decrement <= options.gradient_tolerance * scale_of(cost)) {
          stop(Termination::kGradientTolerance,
               "Gauss-Newton decrement " + Format(decrement / scale_of(cost)) +
                   " <= " + Format(options.gradient_tolerance) + " of the cost");
          break;
        }
      }
      if (!per_step) ++summary.iterations;
    }
    if (per_step) ++summary.iterations;

    const bool with_second_order = options.secant_second_order && second_order.rows() > 0 &&
                                   last_relative_decrease < kSecantPhase;
    Eigen::MatrixXd hessian =
        with_second_order ? Eigen::MatrixXd(model.jtj + second_order) : model.jtj;
    Eigen::MatrixXd damped = hessian;
    damped.diagonal() += mu * diagonal;
    Eigen::LDLT<Eigen::MatrixXd> ldlt(damped);
    if (with_second_order && !(ldlt.info() == Eigen::Success && ldlt.isPositive())) {
      hessian = model.jtj;
      damped = hessian;
      damped.diagonal() += mu * diagonal;
      ldlt.compute(damped);
    }
    const Eigen::VectorXd delta = ldlt.solve(-model.jtr);
    bool accepted = false;
    if (ldlt.info() == Eigen::Success && delta.allFinite()) {
      Eigen::VectorXd trial = problem.Plus(*x, delta);
      double trial_cost = 0.0;
      if (problem.Evaluate(trial, &trial_cost) && std::isfinite(trial_cost) && trial_cost < cost) {
        accepted = true;
        const double decrease = cost - trial_cost;
        const double relative = decrease / scale_of(cost);
        last_relative_decrease = relative;
        if (options.damping_rule == DampingRule::kGainRatio) {
          const double predicted =
              -(model.scale * (2.0 * delta.dot(model.jtr) + delta.dot(hessian * delta)));
          const double rho = predicted > 0.0 ? decrease / predicted : 0.0;
          mu = std::max(mu * std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3)),
                        options.min_damping);
          nu = 2.0;
        } else {
          mu = std::max(mu / options.damping_factor, options.min_damping);
        }
        const double step = (trial - *x).norm();
        const bool flat = decrease <= options.step_max_decrease * scale_of(cost);
        problem.Accept(trial);
        x->swap(trial);
        cost = trial_cost;
        linearized = false;
        rejections_in_a_row = 0;
        ++summary.successful_steps;
        if (relative < options.function_tolerance) {
          if (++small_decreases_in_a_row >= options.function_tolerance_repeats) {
            stop(Termination::kFunctionTolerance,
                 "relative decrease " + Format(relative) + " < " +
                     Format(options.function_tolerance) + " on " +
                     std::to_string(options.function_tolerance_repeats) +
                     (options.function_tolerance_repeats == 1 ? " step" : " steps in a row"));
            break;
          }
        } else {
          small_decreases_in_a_row = 0;
        }
        if (options.step_tolerance > 0.0 && flat &&
            step <= options.step_tolerance * (x->norm() + options.step_tolerance)) {
          stop(Termination::kStepTolerance, "step " + Format(step) + " below tolerance " +
                                                Format(options.step_tolerance) +
                                                " relative to |x|");
          break;
        }
      }
    }
    if (!accepted) {
      ++summary.unsuccessful_steps;
      ++rejections_in_a_row;
      if (options.damping_rule == DampingRule::kGainRatio) {
        mu *= nu;
        nu *= 2.0;
      } else {
        mu *= options.damping_factor;
      }
      if (mu > options.max_damping) {
        stop(Termination::kNoProgress, "no step lowers the cost (damping " + Format(mu) +
                                           " above " + Format(options.max_damping) + ")");
        break;
      }
      if (rejections_in_a_row >= options.max_consecutive_rejections) {
        stop(Termination::kNoProgress, "no step lowers the cost (" +
                                           std::to_string(rejections_in_a_row) +
                                           " damped steps rejected in a row)");
        break;
      }
    }
  }

  summary.final_cost = cost;
  summary.final_damping = mu;
  if (options.check_rank_at_solution && summary.termination_type != Termination::kIllConditioned) {
    if (!linearized && !linearize()) {
      stop(Termination::kIllConditioned, "the Gauss-Newton model is not finite");
    } else {
      const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(model.jtj);
      summary.rank = cod.rank();
      if (summary.rank < model.jtj.rows()) {
        const bool converged = summary.converged;
        const std::string ended = ToString(summary.termination_type);
        stop(Termination::kIllConditioned,
             "J'J has rank " + std::to_string(summary.rank) + " < " +
                 std::to_string(model.jtj.rows()) +
                 " at the solution: the parameters are not identifiable (iteration ended: " +
                 ended + ")");
        summary.converged = converged;
      }
    }
  }
  return summary;
}

}  // namespace rigloop::core
