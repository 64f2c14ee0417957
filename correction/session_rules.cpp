#include "correction/session_rules.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "correction/drive_safety.hpp"

namespace rigloop::correction {

std::string PercentText(double percent) {
  std::ostringstream out;
  out << std::setprecision(4) << percent << " %";
  return out.str();
}

EvaluationWindow RequireEvaluationWindow(Eigen::Index samples, double sample_rate_hz,
                                         double taper_s, double begin_s, double end_s) {
  const Eigen::Index taper = TaperSamples(taper_s, sample_rate_hz);
  if (2 * taper >= samples) {
    std::ostringstream out;
    out << "reference refused: " << samples << " samples ("
        << static_cast<double>(samples) / sample_rate_hz << " s) do not hold the two " << taper_s
        << " s tapers of every drive (correction.safety.taper_s)";
    throw std::invalid_argument(out.str());
  }
  EvaluationWindow window = WindowWithoutTaper(samples, taper);
  if (begin_s >= 0) window.begin = static_cast<Eigen::Index>(std::lround(begin_s * sample_rate_hz));
  if (end_s >= 0) window.end = static_cast<Eigen::Index>(std::lround(end_s * sample_rate_hz));
  if (window.begin < 0 || window.end > samples || window.size() <= 0) {
    throw std::invalid_argument("reference refused: the evaluation window lies outside the record");
  }
  return window;
}

std::string RefusalMessage(int index, const std::string& why, int best_index,
                           const std::string& error_name, double best_error_percent) {
  std::string message = "iteration " + std::to_string(index) + ": " + why;
  if (best_index >= 0) {
    message += "; best drive kept (iteration " + std::to_string(best_index) + ", " + error_name +
               " " + PercentText(best_error_percent) + ")";
  } else {
    message += "; no drive was measured";
  }
  return message;
}

}  // namespace rigloop::correction
