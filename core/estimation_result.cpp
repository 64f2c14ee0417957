#include "core/estimation_result.hpp"

#include <sstream>

namespace rigloop::core {

std::string ToString(EstimationStatus status) {
  switch (status) {
    case EstimationStatus::kConverged:
      return "converged";
    case EstimationStatus::kMaxIterations:
      return "max_iterations";
    case EstimationStatus::kNoProgress:
      return "no_progress";
    case EstimationStatus::kIllConditioned:
      return "ill_conditioned";
    case EstimationStatus::kStopped:
      return "stopped";
  }
  return "unknown";
}

std::string EstimationSummary::BriefReport() const {
  std::ostringstream out;
  out.precision(6);
  out << method << ": " << ToString(status);
  if (iterations > 0) out << " after " << iterations << " iterations";
  out << " (" << starts << (starts == 1 ? " start" : " starts") << "), loss " << loss;
  if (iterations > 0) out << " (from " << initial_loss << ")";
  out << ", " << wall_s << " s";
  if (!message.empty()) out << ": " << message;
  return out.str();
}

}  // namespace rigloop::core
