#include "services/campaign/vehicle_model.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <iomanip>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <utility>

#include "core/drive_check.hpp"
#include "core/levenberg_marquardt.hpp"

namespace rigloop::services {
namespace {

// FittedVehicleParameters with where each lives in `c`.
std::vector<std::pair<std::string, double*>> VehicleParameterPointers(
    rig_sim::RoadSimulatorConfig& c) {
  std::vector<std::pair<std::string, double*>> p = {
      {"body.sprung_mass_kg", &c.body.sprung_mass_kg},
      {"body.pitch_inertia_kg_m2", &c.body.pitch_inertia_kg_m2}};
  for (auto [name, a] : {std::pair{"front", &c.front}, std::pair{"rear", &c.rear}}) {
    const std::string k = name;
    p.push_back({k + ".unsprung_mass_kg", &a->unsprung_mass_kg});
    p.push_back({k + ".spring_n_m", &a->spring_n_m});
    p.push_back({k + ".tyre_stiffness_n_m", &a->tyre_stiffness_n_m});
    p.push_back({k + ".damper.rebound_low_n_s_m", &a->damper.rebound_low_n_s_m});
    p.push_back({k + ".damper.rebound_high_n_s_m", &a->damper.rebound_high_n_s_m});
    p.push_back({k + ".damper.compression_low_n_s_m", &a->damper.compression_low_n_s_m});
    p.push_back({k + ".damper.compression_high_n_s_m", &a->damper.compression_high_n_s_m});
  }
  if (c.layout == rig_sim::VehicleLayout::kFullCar) {
    p.push_back({"body.roll_inertia_kg_m2", &c.body.roll_inertia_kg_m2});
  }
  p.push_back({"valve.rated_flow_m3_s", &c.actuator.valve.rated_flow_m3_s});
  p.push_back({"oil.bulk_modulus_pa", &c.actuator.oil.bulk_modulus_pa});
  p.push_back({"actuator.moving_mass_kg", &c.actuator.actuator.moving_mass_kg});
  return p;
}

// The fit's problem (the header's F): residuals of M_x on every record's window, each record's
// scaled by sqrt(w_k N / N_k) (N the residuals of all records: F = r'r / N is the header's sum;
// one record of weight 1 is the run's F as it was), the Jacobian's columns simulated on
// `threads` threads (each column its own models: the same numbers on any count). `stop` is read
// before every record's simulation (core::EstimationStopped): a stop within one simulation, where
// the minimiser reads it once per step (a linearisation is a simulation per parameter).
class VehicleFitProblem final : public core::LevenbergMarquardtProblem {
 public:
  VehicleFitProblem(const rig_sim::RoadSimulatorConfig& start,
                    std::vector<VehicleFitRecord> records, double fs, int threads,
                    const core::StopFlag* stop)
      : start_(start), records_(std::move(records)), fs_(fs), threads_(threads), stop_(stop) {
    Eigen::Index total = 0;
    for (const VehicleFitRecord& r : records_) total += r.measured.size();
    for (const VehicleFitRecord& r : records_) {
      const auto rows = static_cast<double>(r.measured.rows());
      const double weight =
          std::sqrt(r.weight * static_cast<double>(total) / static_cast<double>(r.measured.size()));
      scales_.push_back((r.measured.colwise().squaredNorm() / rows).cwiseSqrt().cwiseInverse() *
                        weight);
    }
    size_ = total;
  }
  bool Evaluate(const Eigen::VectorXd& x, double* cost) override {
    if (!Residual(x, &last_)) return false;
    ++simulations_;
    *cost = last_.squaredNorm() / static_cast<double>(last_.size());
    return true;
  }
  void Accept(const Eigen::VectorXd&) override { current_ = last_; }
  void Linearize(const Eigen::VectorXd& x, core::GaussNewtonModel* model) override {
    constexpr double kStep = 0.01;
    Eigen::MatrixXd j(current_.size(), x.size());
    std::vector<std::string> failed(static_cast<std::size_t>(x.size()));
    std::atomic<bool> stopped = false;
    const auto column = [&](Eigen::Index k) {
      if (stopped) return;
      try {
        Eigen::VectorXd xk = x, rk;
        xk[k] += kStep;
        if (Residual(xk, &rk)) {
          j.col(k) = (rk - current_) / kStep;
          return;
        }
        xk[k] -= 2 * kStep;  // the forward step left M's domain: the backward one
        if (Residual(xk, &rk)) {
          j.col(k) = (current_ - rk) / kStep;
          return;
        }
        failed[static_cast<std::size_t>(k)] = "no simulation either side";
      } catch (const core::EstimationStopped&) {
        stopped = true;  // the other columns end at their next record
      } catch (const std::exception& e) {
        failed[static_cast<std::size_t>(k)] = e.what();
      }
    };
    const int workers = std::max(1, std::min<int>(threads_, static_cast<int>(x.size())));
    std::vector<std::thread> pool;
    for (int w = 1; w < workers; ++w) {
      pool.emplace_back([&, w] {
        for (Eigen::Index k = w; k < x.size(); k += workers) column(k);
      });
    }
    for (Eigen::Index k = 0; k < x.size(); k += workers) column(k);
    for (std::thread& t : pool) t.join();
    if (stopped) throw core::EstimationStopped();
    simulations_ += static_cast<int>(x.size());
    for (std::size_t k = 0; k < failed.size(); ++k) {
      if (!failed[k].empty()) {
        throw std::runtime_error("vehicle model fit: no Jacobian column for " + names_[k] + ": " +
                                 failed[k]);
      }
    }
    model->jtj = j.transpose() * j;
    model->jtr = j.transpose() * current_;
    model->scale = 1.0 / static_cast<double>(current_.size());
  }
  int simulations() const { return simulations_; }

 private:
  bool Residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) const {
    const rig_sim::RoadSimulatorConfig c = WithLogFactors(start_, x);
    std::string error;
    if (!c.Validate(&error)) return false;
    r->resize(size_);
    Eigen::Index at = 0;
    for (std::size_t k = 0; k < records_.size(); ++k) {
      core::ThrowIfStopped(stop_);
      Eigen::MatrixXd y;
      try {
        rig_sim::RoadSimulatorRig model(c);
        // The window's rows (a drive played on to rest after it: FitVehicleModelToRecords).
        y = model.Play(records_[k].drive, fs_, {0})
                .samples.topLeftCorner(records_[k].measured.rows(), records_[k].measured.cols());
      } catch (const std::exception&) {
        return false;  // a parameter set M cannot simulate: outside the domain
      }
      const Eigen::MatrixXd e = (records_[k].measured - y) * scales_[k].asDiagonal();
      r->segment(at, e.size()) = Eigen::Map<const Eigen::VectorXd>(e.data(), e.size());
      at += e.size();
    }
    return r->allFinite();
  }

  rig_sim::RoadSimulatorConfig start_;
  std::vector<VehicleFitRecord> records_;
  double fs_;
  int threads_;
  const core::StopFlag* stop_;
  std::vector<std::string> names_ = FittedVehicleParameters(start_);
  std::vector<Eigen::VectorXd> scales_;
  Eigen::Index size_ = 0;
  Eigen::VectorXd last_, current_;
  int simulations_ = 0;
};

}  // namespace

std::string ToString(CorrectionModel model) {
  return model == CorrectionModel::kNonlinear ? "nonlinear" : "linear";
}

CorrectionModel CorrectionModelFromString(const std::string& name) {
  if (name == "linear") return CorrectionModel::kLinear;
  if (name == "nonlinear") return CorrectionModel::kNonlinear;
  throw std::invalid_argument("unknown correction model '" + name +
                              "' (expected linear or nonlinear)");
}

std::string ToString(VehicleRefit refit) {
  return refit == VehicleRefit::kReplays ? "replays" : "none";
}

VehicleRefit VehicleRefitFromString(const std::string& name) {
  if (name == "none") return VehicleRefit::kNone;
  if (name == "replays") return VehicleRefit::kReplays;
  throw std::invalid_argument("unknown vehicle model refit '" + name +
                              "' (expected none or replays)");
}

bool VehicleModelOptions::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (model == CorrectionModel::kLinear) return true;
  if (!start) {
    return fail(
        "vehicle_model.file: correction.model nonlinear needs the vehicle model (a "
        "road-simulator rig YAML)");
  }
  std::string why;
  if (!start->Validate(&why)) return fail("vehicle_model: " + why);
  if (fit_linearisations < 0) return fail("vehicle_model.fit_linearisations must be >= 0");
  if (!(fit_duration_s >= 0 && std::isfinite(fit_duration_s))) {
    return fail("vehicle_model.fit_duration_s must be >= 0");
  }
  if (fit_threads < 1 || fit_threads > 64) {
    return fail("vehicle_model.fit_threads must lie in [1, 64]");
  }
  if (inner_iterations < 1) return fail("vehicle_model.inner_iterations must be >= 1");
  if (refit_linearisations < 1) return fail("vehicle_model.refit_linearisations must be >= 1");
  return true;
}

rig_sim::RoadSimulatorConfig NoiseFreeModel(rig_sim::RoadSimulatorConfig c) {
  auto& t = c.actuator.transducers;
  t.displacement.noise_std = 0.0;
  t.displacement.bits = 32;
  t.force.noise_std = 0.0;
  t.force.bits = 32;
  for (auto* a : {&c.accelerometers.body, &c.accelerometers.wheel}) {
    a->noise_std = 0.0;
    a->bits = 32;
  }
  return c;
}

std::vector<std::string> FittedVehicleParameters(const rig_sim::RoadSimulatorConfig& config) {
  rig_sim::RoadSimulatorConfig c = config;
  std::vector<std::string> names;
  for (const auto& [name, value] : VehicleParameterPointers(c)) names.push_back(name);
  return names;
}

std::vector<double> FittedVehicleValues(const rig_sim::RoadSimulatorConfig& config) {
  rig_sim::RoadSimulatorConfig c = config;
  std::vector<double> values;
  for (const auto& [name, value] : VehicleParameterPointers(c)) values.push_back(*value);
  return values;
}

Eigen::MatrixXd MakeSafeDrives(const Eigen::MatrixXd& drive, double sample_rate_hz,
                               const std::vector<correction::DriveChannelLimits>& limits,
                               const correction::DriveSafetyOptions& safety, std::string* notes) {
  Eigen::MatrixXd out = drive;
  for (std::size_t c = 0; c < limits.size(); ++c) {
    const auto col = static_cast<Eigen::Index>(c);
    const correction::SafeDrive safe =
        correction::MakeSafeDrive(drive.col(col), sample_rate_hz, limits[c].limits, safety);
    if (safe.refused) {
      throw std::invalid_argument("drive refused: " + limits[c].name + ": " + safe.message);
    }
    if (safe.clipped && notes != nullptr) *notes += limits[c].name + " clipped; ";
    out.col(col) = safe.drive_m;
  }
  return out;
}

Eigen::MatrixXd UndoTapers(const Eigen::MatrixXd& drive, double sample_rate_hz,
                           const correction::DriveSafetyOptions& safety) {
  Eigen::MatrixXd out = drive;
  const Eigen::Index taper = correction::TaperSamples(safety.taper_s, sample_rate_hz);
  for (Eigen::Index c = 0; c < out.cols(); ++c) correction::UndoCosineTaper(out.col(c), taper);
  return out;
}

rig_sim::RoadSimulatorConfig WithLogFactors(const rig_sim::RoadSimulatorConfig& start,
                                            const Eigen::VectorXd& log_factors) {
  rig_sim::RoadSimulatorConfig c = start;
  const auto p = VehicleParameterPointers(c);
  if (log_factors.size() != static_cast<Eigen::Index>(p.size())) {
    throw std::invalid_argument("vehicle model: " + std::to_string(log_factors.size()) +
                                " fitted factors for " + std::to_string(p.size()) + " parameters");
  }
  for (std::size_t j = 0; j < p.size(); ++j) {
    *p[j].second *= std::exp(log_factors[static_cast<Eigen::Index>(j)]);
  }
  return c;
}

namespace {

// The rows FitVehicleModel fits: the first options.fit_duration_s (all when 0 or longer).
Eigen::Index FittedRows(Eigen::Index rows, double sample_rate_hz,
                        const VehicleModelOptions& options) {
  if (!(options.fit_duration_s > 0)) return rows;
  return std::min(rows,
                  static_cast<Eigen::Index>(std::llround(options.fit_duration_s * sample_rate_hz)));
}

// The first n rows of `drive` as the fit plays them on M. M checks every drive it plays, its
// return to rest after the last sample too: a window cut where the drive moves (a replay's,
// mostly) is refused at every point, so a fit on it could not start. Such a window is played on
// with the record's own drive faded to rest over up to 1 s after it (a cosine); only the
// window's rows are compared (M is causal). A window M accepts is played as it is.
Eigen::MatrixXd WindowAsPlayed(const Eigen::MatrixXd& drive, Eigen::Index n, double sample_rate_hz,
                               const std::vector<rig_sim::DriveChannel>& channels) {
  Eigen::MatrixXd u = drive.topRows(n);
  bool accepted = true;
  for (Eigen::Index col = 0; col < u.cols() && accepted; ++col) {
    accepted = static_cast<std::size_t>(col) >= channels.size() ||
               core::CheckDrive(u.col(col), sample_rate_hz, sample_rate_hz,
                                channels[static_cast<std::size_t>(col)].limits)
                   .accepted;
  }
  if (accepted) return u;
  const Eigen::Index fade = std::min<Eigen::Index>(
      drive.rows() - n, static_cast<Eigen::Index>(std::llround(sample_rate_hz)));
  u = drive.topRows(n + fade);
  if (n + fade < drive.rows()) {  // else the record's own end, at rest
    for (Eigen::Index j = 0; j < fade; ++j) {
      u.row(n + j) *= 0.5 * (1.0 + std::cos(std::numbers::pi * static_cast<double>(j + 1) /
                                            static_cast<double>(fade + 1)));
    }
  }
  return u;
}

}  // namespace

void RequireVehicleModelSimulates(const rig_sim::RoadSimulatorConfig& start,
                                  const Eigen::MatrixXd& drive, double sample_rate_hz,
                                  const VehicleModelOptions& options, const std::string& source) {
  const Eigen::Index n = FittedRows(drive.rows(), sample_rate_hz, options);
  std::ostringstream where;
  where << source << ": its start cannot be simulated on the identification run's first "
        << static_cast<double>(n) / sample_rate_hz << " s (what the fit simulates first)";
  std::string why;
  try {
    rig_sim::RoadSimulatorRig model(start);
    // What the fit plays first: the window, played on to rest where it is cut mid-motion.
    const Eigen::MatrixXd u = WindowAsPlayed(drive, n, sample_rate_hz, model.drive_channels());
    if (!model.Play(u, sample_rate_hz, {0}).samples.allFinite()) {
      why = "the response holds NaN or inf";
    }
  } catch (const std::exception& e) {
    why = e.what();
  }
  if (why.empty()) return;
  std::replace(why.begin(), why.end(), '\n', ' ');
  throw std::invalid_argument(where.str() + ": " + why);
}

std::vector<double> VehicleRecordWeights(int replays) {
  if (replays <= 0) return {1.0};
  std::vector<double> w(static_cast<std::size_t>(replays) + 1, 0.5 / replays);
  w[0] = 0.5;
  return w;
}

VehicleModelFit FitVehicleModelToRecords(const rig_sim::RoadSimulatorConfig& start,
                                         const std::vector<VehicleFitRecord>& records,
                                         double sample_rate_hz, const VehicleModelOptions& options,
                                         const Eigen::VectorXd& x0, int linearisations,
                                         const core::StopFlag* stop) {
  if (records.empty()) throw std::invalid_argument("vehicle model fit: no record to fit");
  VehicleModelFit fit;
  fit.parameters = FittedVehicleParameters(start);
  if (x0.size() != static_cast<Eigen::Index>(fit.parameters.size())) {
    throw std::invalid_argument("vehicle model fit: " + std::to_string(x0.size()) +
                                " start factors for " + std::to_string(fit.parameters.size()) +
                                " parameters");
  }
  std::vector<VehicleFitRecord> cut;
  const rig_sim::RoadSimulatorRig limits(start);  // M's drive channels and their limits
  // The corners' channels are fitted, not the body points' (accelerometers.body_points, after
  // them): on a rigid body those are linear combinations of the body corners' accelerations, so
  // they would only weigh the body more.
  const auto fitted_channels = 4 * static_cast<Eigen::Index>(rig_sim::CornersOf(start).size());
  for (std::size_t k = 0; k < records.size(); ++k) {
    const VehicleFitRecord& record = records[k];
    const std::string which = "vehicle model fit: record " + std::to_string(k + 1) + ": ";
    if (record.drive.rows() != record.measured.rows()) {
      throw std::invalid_argument(which + "the drive has " + std::to_string(record.drive.rows()) +
                                  " samples, the response " +
                                  std::to_string(record.measured.rows()));
    }
    if (record.measured.cols() != static_cast<Eigen::Index>(limits.response_channels().size())) {
      throw std::invalid_argument(which + "the response has " +
                                  std::to_string(record.measured.cols()) + " channels, the model " +
                                  std::to_string(limits.response_channels().size()));
    }
    if (!(record.weight > 0 && std::isfinite(record.weight))) {
      throw std::invalid_argument(which + "the weight must be positive");
    }
    const Eigen::Index n = FittedRows(record.drive.rows(), sample_rate_hz, options);
    if (n < 2) throw std::invalid_argument(which + "the fitted window is empty");
    VehicleFitRecord c{WindowAsPlayed(record.drive, n, sample_rate_hz, limits.drive_channels()),
                       record.measured.topLeftCorner(n, fitted_channels), record.weight};
    for (Eigen::Index col = 0; col < c.measured.cols(); ++col) {
      if (!(c.measured.col(col).squaredNorm() > 0)) {
        throw std::invalid_argument(which + "response channel " + std::to_string(col) +
                                    " is zero over the fitted window");
      }
    }
    fit.window_s += static_cast<double>(n) / sample_rate_hz;
    cut.push_back(std::move(c));
  }
  VehicleFitProblem problem(start, std::move(cut), sample_rate_hz, options.fit_threads, stop);
  fit.log_factors = x0;
  core::LevenbergMarquardtOptions o;
  o.max_iterations = linearisations;
  o.iteration_unit = core::IterationUnit::kLinearization;
  o.initial_damping = 1e-2;
  o.function_tolerance = 1e-4;
  o.stop = stop;
  const core::LevenbergMarquardtSummary s =
      core::MinimizeLevenbergMarquardt(o, problem, &fit.log_factors);
  fit.initial_cost = s.initial_cost;
  fit.final_cost = s.final_cost;
  fit.linearisations = s.iterations;
  fit.simulations = problem.simulations();
  fit.report = s.BriefReport();
  return fit;
}

VehicleModelFit FitVehicleModel(const rig_sim::RoadSimulatorConfig& start,
                                const Eigen::MatrixXd& drive, const Eigen::MatrixXd& measured,
                                double sample_rate_hz, const VehicleModelOptions& options,
                                const core::StopFlag* stop) {
  const Eigen::VectorXd x0 =
      Eigen::VectorXd::Zero(static_cast<Eigen::Index>(FittedVehicleParameters(start).size()));
  return FitVehicleModelToRecords(start, {{drive, measured, 1.0}}, sample_rate_hz, options, x0,
                                  options.fit_linearisations, stop);
}

std::string SerializeVehicleModelFit(const VehicleModelFit& fit) {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "rigloop.vehicle_model_fit/1\n"
      << "window_s " << fit.window_s << "\n"
      << "initial_cost " << fit.initial_cost << "\n"
      << "final_cost " << fit.final_cost << "\n"
      << "linearisations " << fit.linearisations << "\n"
      << "simulations " << fit.simulations << "\n"
      << "report " << fit.report << "\n";
  for (std::size_t j = 0; j < fit.parameters.size(); ++j) {
    out << "log_factor " << fit.parameters[j] << " "
        << fit.log_factors[static_cast<Eigen::Index>(j)] << "\n";
  }
  return out.str();
}

VehicleModelFit DeserializeVehicleModelFit(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || line != "rigloop.vehicle_model_fit/1") {
    throw std::invalid_argument("not a rigloop.vehicle_model_fit/1 file");
  }
  VehicleModelFit fit;
  std::vector<double> factors;
  int number = 1;
  const auto number_of = [&](const std::string& value) {
    std::size_t used = 0;
    double x = 0.0;
    try {
      x = std::stod(value, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != value.size()) {
      throw std::invalid_argument("line " + std::to_string(number) + ": '" + value +
                                  "' is not a number");
    }
    return x;
  };
  while (std::getline(in, line)) {
    ++number;
    const std::size_t space = line.find(' ');
    const std::string key = line.substr(0, space);
    const std::string value = space == std::string::npos ? "" : line.substr(space + 1);
    if (key == "window_s") {
      fit.window_s = number_of(value);
    } else if (key == "initial_cost") {
      fit.initial_cost = number_of(value);
    } else if (key == "final_cost") {
      fit.final_cost = number_of(value);
    } else if (key == "linearisations") {
      fit.linearisations = static_cast<int>(number_of(value));
    } else if (key == "simulations") {
      fit.simulations = static_cast<int>(number_of(value));
    } else if (key == "report") {
      fit.report = value;
    } else if (key == "log_factor") {
      const std::size_t split = value.find(' ');
      if (split == std::string::npos) {
        throw std::invalid_argument("line " + std::to_string(number) + ": log_factor NAME VALUE");
      }
      fit.parameters.push_back(value.substr(0, split));
      factors.push_back(number_of(value.substr(split + 1)));
      // The fit accepts only points where M simulates: NaN or inf was not written by it.
      if (!std::isfinite(factors.back())) {
        throw std::invalid_argument("line " + std::to_string(number) + ": the log factor of " +
                                    fit.parameters.back() + " is not finite");
      }
    } else {
      throw std::invalid_argument("line " + std::to_string(number) + ": unknown key '" + key + "'");
    }
  }
  fit.log_factors =
      Eigen::Map<const Eigen::VectorXd>(factors.data(), static_cast<Eigen::Index>(factors.size()));
  return fit;
}

void RequireVehicleModelFits(const rig_sim::MultiChannelPlant& model,
                             const rig_sim::MultiChannelPlant& rig, const std::string& source) {
  if (!core::SameSampleRate(model.sample_rate_hz(), rig.sample_rate_hz())) {
    throw std::invalid_argument(source + ": the vehicle model runs at " +
                                std::to_string(model.sample_rate_hz()) + " Hz, the rig at " +
                                std::to_string(rig.sample_rate_hz()) + " Hz");
  }
  // The channels' names, position by position ("none" past the end of the shorter list).
  const auto require_same = [&](const auto& mine, const auto& theirs, const std::string& what,
                                const std::string& why) {
    for (std::size_t i = 0; i < std::max(mine.size(), theirs.size()); ++i) {
      const std::string m = i < mine.size() ? mine[i].name : "none";
      const std::string r = i < theirs.size() ? theirs[i].name : "none";
      if (m != r) {
        throw std::invalid_argument(source + ": the vehicle model's " + what + " channel " +
                                    std::to_string(i + 1) + " is '" + m + "', the rig's '" + r +
                                    "'" + why);
      }
    }
  };
  require_same(model.drive_channels(), rig.drive_channels(), "drive",
               " (the model must have every drive channel the campaign plays, in its order)");
  // M's own drive check and motion guard act inside the fit and every inner solve: with other
  // limits they would refuse (or pass) what the rig's do not.
  for (std::size_t i = 0; i < rig.drive_channels().size(); ++i) {
    const core::RigLimits& ml = model.drive_channels()[i].limits;
    const core::RigLimits& rl = rig.drive_channels()[i].limits;
    if (ml.stroke_m != rl.stroke_m || ml.velocity_m_s != rl.velocity_m_s ||
        ml.acceleration_m_s2 != rl.acceleration_m_s2) {
      std::ostringstream why;
      why.precision(10);
      why << source << ": the vehicle model's drive channel '" << rig.drive_channels()[i].name
          << "' has other limits than the rig's (stroke " << ml.stroke_m << " m, velocity "
          << ml.velocity_m_s << " m/s, acceleration " << ml.acceleration_m_s2
          << " m/s^2; the rig's " << rl.stroke_m << " m, " << rl.velocity_m_s << " m/s, "
          << rl.acceleration_m_s2 << " m/s^2)";
      throw std::invalid_argument(why.str());
    }
  }
  require_same(model.response_channels(), rig.response_channels(), "response", "");
}

ModelChangePlant::ModelChangePlant(rig_sim::RoadSimulatorRig& model, Eigen::MatrixXd base,
                                   std::vector<correction::DriveChannelLimits> limits,
                                   correction::DriveSafetyOptions safety)
    : model_(model), base_(std::move(base)), limits_(std::move(limits)), safety_(safety) {
  base_response_ = model_
                       .Play(MakeSafeDrives(base_, model_.sample_rate_hz(), limits_, safety_),
                             model_.sample_rate_hz(), {0})
                       .samples;
}

rig_sim::MultiChannelResponse ModelChangePlant::Play(const Eigen::MatrixXd& drives,
                                                     double sample_rate_hz,
                                                     const rig_sim::PlayOptions& options) {
  if (drives.rows() != base_.rows() || drives.cols() != base_.cols()) {
    throw std::invalid_argument("drive refused: not the base drive's shape");
  }
  rig_sim::MultiChannelResponse r =
      model_.Play(MakeSafeDrives(base_ + UndoTapers(drives, sample_rate_hz, safety_),
                                 sample_rate_hz, limits_, safety_),
                  sample_rate_hz, options);
  r.samples -= base_response_;
  return r;
}

}  // namespace rigloop::services
