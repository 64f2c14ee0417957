#include "rig_sim/road_simulator_config.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace rigloop::rig_sim {
namespace {

// Collects the first failure as "<key> = <value>: <reason>".
class Checker {
 public:
  explicit Checker(std::string* error) : error_(error) {}
  bool ok() const { return ok_; }
  // lo < value <= hi (lo <= value when closed_low).
  void Range(const std::string& key, double value, double lo, double hi, bool closed_low = false) {
    if (!ok_) return;
    const bool in = std::isfinite(value) && (closed_low ? value >= lo : value > lo) && value <= hi;
    if (!in) {
      std::ostringstream reason;
      reason << "must be in " << (closed_low ? "[" : "(") << lo << ", " << hi << "]";
      Fail(key, value, reason.str());
    }
  }
  void Require(bool condition, const std::string& key, double value, const std::string& reason) {
    if (ok_ && !condition) Fail(key, value, reason);
  }
  void Fail(const std::string& key, double value, const std::string& reason) {
    std::ostringstream out;
    out << key << " = " << value << ": " << reason;
    Set(out.str());
  }
  // "<key> <value> <reason>": for a value that is not a number.
  void FailText(const std::string& key, const std::string& value, const std::string& reason) {
    Set(key + " " + value + " " + reason);
  }

 private:
  void Set(const std::string& message) {
    if (!ok_) return;
    ok_ = false;
    if (error_ != nullptr) *error_ = message;
  }

  std::string* error_;
  bool ok_ = true;
};

void CheckAxle(Checker& c, const std::string& axle, const RoadSimulatorConfig::Axle& a,
               bool full_car) {
  c.Range(axle + ".unsprung_mass_kg", a.unsprung_mass_kg, 0.0, 1e4);
  c.Range(axle + ".spring_n_m", a.spring_n_m, 0.0, 1e8);
  c.Range(axle + ".tyre_stiffness_n_m", a.tyre_stiffness_n_m, 0.0, 1e9);
  c.Range(axle + ".tyre_damping_n_s_m", a.tyre_damping_n_s_m, 0.0, 1e6, true);
  c.Range(axle + ".anti_roll_bar_n_m", a.anti_roll_bar_n_m, 0.0, 1e8, true);
  c.Require(full_car || a.anti_roll_bar_n_m == 0.0, axle + ".anti_roll_bar_n_m",
            a.anti_roll_bar_n_m, "a half car has one wheel per axle, no anti-roll bar");
  c.Range(axle + ".track_m", a.track_m, 0.0, 10.0);
  const Msp25Config::Damper& d = a.damper;
  const std::string k = axle + ".damper.";
  c.Range(k + "rebound_low_n_s_m", d.rebound_low_n_s_m, 0.0, 1e6, true);
  c.Range(k + "rebound_high_n_s_m", d.rebound_high_n_s_m, 0.0, 1e6, true);
  c.Range(k + "rebound_knee_m_s", d.rebound_knee_m_s, 0.0, 10.0);
  c.Range(k + "compression_low_n_s_m", d.compression_low_n_s_m, 0.0, 1e6, true);
  c.Range(k + "compression_high_n_s_m", d.compression_high_n_s_m, 0.0, 1e6, true);
  c.Range(k + "compression_knee_m_s", d.compression_knee_m_s, 0.0, 10.0);
  c.Range(k + "blend_velocity_m_s", d.blend_velocity_m_s, 0.0, 1.0);
}

void CheckAccelerometer(Checker& c, const std::string& key,
                        const RoadSimulatorConfig::Accelerometer& a) {
  c.Range(key + ".range", a.range, 0.0, 1e5);
  c.Range(key + ".bits", a.bits, 1.0, 32.0, true);
  c.Range(key + ".noise_std", a.noise_std, 0.0, 0.1 * a.range, true);
}

// Names, positions and count of the extra body accelerometers (each becomes a response channel
// "body.<name>.acceleration", so a name must be a plain word and differ from every corner's).
// Each is named by its place in the list, as the loader names it: accelerometers.body_points[2].
void CheckBodyPoints(Checker& c, const RoadSimulatorConfig& config) {
  constexpr std::size_t kMaxPoints = 16;
  const auto& points = config.accelerometers.body_points;
  c.Range("accelerometers.body_points (count)", static_cast<double>(points.size()), 0.0,
          static_cast<double>(kMaxPoints), true);
  const bool full = config.layout == VehicleLayout::kFullCar;
  const std::vector<Corner> corners = CornersOf(config);
  for (std::size_t p = 0; p < points.size(); ++p) {
    const RoadSimulatorConfig::BodyPoint& point = points[p];
    const std::string key = "accelerometers.body_points[" + std::to_string(p + 1) + "]";
    const bool word =
        !point.name.empty() && point.name.size() <= 40 &&
        point.name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") == std::string::npos;
    bool clash = false;
    for (const Corner& corner : corners) clash = clash || corner.name == point.name;
    bool twice = false;
    for (std::size_t q = 0; q < p; ++q) twice = twice || points[q].name == point.name;
    const char* reason = !word   ? "must be 1-40 of a-z, 0-9 and _"
                         : clash ? "is a corner's (its channel would be the corner's)"
                         : twice ? "is an earlier point's"
                                 : nullptr;
    if (reason != nullptr) {
      c.FailText(key + ".name", "'" + point.name + "'", reason);
      return;
    }
    c.Range(key + ".x_m", point.x_m, -10.0, 10.0, true);
    c.Range(key + ".y_m", point.y_m, -5.0, 5.0, true);
    c.Require(full || point.y_m == 0.0, key + ".y_m", point.y_m,
              "a half car has no roll: its points lie on its centre line");
  }
}

// The damper law of the MSP25's specimen with a passenger car's coefficients at the wheel.
Msp25Config::Damper CarDamper(double rebound_low, double rebound_high, double compression_low,
                              double compression_high) {
  Msp25Config::Damper d;
  d.rebound_low_n_s_m = rebound_low;
  d.rebound_high_n_s_m = rebound_high;
  d.rebound_knee_m_s = 0.12;
  d.compression_low_n_s_m = compression_low;
  d.compression_high_n_s_m = compression_high;
  d.compression_knee_m_s = 0.12;
  return d;
}

}  // namespace

const char* ToString(VehicleLayout layout) {
  return layout == VehicleLayout::kFullCar ? "four_poster" : "two_post_halfcar";
}

VehicleLayout VehicleLayoutFromString(const std::string& text) {
  if (text == "two_post_halfcar") return VehicleLayout::kHalfCar;
  if (text == "four_poster") return VehicleLayout::kFullCar;
  throw std::invalid_argument("unknown vehicle layout '" + text +
                              "' (expected two_post_halfcar or four_poster)");
}

RoadSimulatorConfig::RoadSimulatorConfig() {
  actuator.rig_id = rig_id;
  actuator.damper.present = false;
  actuator.actuator.moving_mass_kg = 30.0;  // piston and rod 12 kg, wheel pad 18 kg
  front.damper = CarDamper(3000.0, 1200.0, 1300.0, 500.0);
  rear.unsprung_mass_kg = 37.0;
  rear.spring_n_m = 24e3;
  rear.damper = CarDamper(2600.0, 1000.0, 1100.0, 450.0);
}

bool RoadSimulatorConfig::Validate(std::string* error) const {
  if (rig_id.empty()) {
    if (error != nullptr) *error = "rig_id must not be empty";
    return false;
  }
  if (actuator.damper.present) {
    if (error != nullptr)
      *error = "damper.present: a road simulator's actuator carries no specimen";
    return false;
  }
  if (!actuator.Validate(error)) return false;
  const bool full = layout == VehicleLayout::kFullCar;
  Checker c(error);
  c.Range("body.sprung_mass_kg", body.sprung_mass_kg, 0.0, 1e5);
  c.Range("body.pitch_inertia_kg_m2", body.pitch_inertia_kg_m2, 0.0, 1e6);
  c.Range("body.roll_inertia_kg_m2", body.roll_inertia_kg_m2, 0.0, 1e6);
  c.Range("body.cg_to_front_axle_m", body.cg_to_front_axle_m, 0.0, 10.0);
  c.Range("body.cg_to_rear_axle_m", body.cg_to_rear_axle_m, 0.0, 10.0);
  CheckAxle(c, "front", front, full);
  CheckAxle(c, "rear", rear, full);
  CheckAccelerometer(c, "accelerometers.body", accelerometers.body);
  CheckAccelerometer(c, "accelerometers.wheel", accelerometers.wheel);
  CheckBodyPoints(c, *this);
  if (!c.ok()) return false;
  // Each actuator carries its pad and its corner at rest; half its force rating is left for the
  // motion.
  const double g = actuator.gravity_m_s2;
  for (const Corner& corner : CornersOf(*this)) {
    const double load = StaticTyreLoad(*this, corner) + actuator.actuator.moving_mass_kg * g;
    std::ostringstream reason;
    reason << "the static load of corner " << corner.name << " (" << load
           << " N) must not exceed half of it";
    c.Require(load <= 0.5 * actuator.limits.force_n, "limits.force_n", actuator.limits.force_n,
              reason.str());
  }
  return c.ok();
}

RoadSimulatorConfig TwoPostHalfCarConfig() { return RoadSimulatorConfig{}; }

RoadSimulatorConfig FourPosterConfig() {
  RoadSimulatorConfig c;
  c.layout = VehicleLayout::kFullCar;
  c.rig_id = "four-poster-sim";
  c.actuator.rig_id = c.rig_id;
  c.body.sprung_mass_kg = 1400.0;
  c.body.pitch_inertia_kg_m2 = 2100.0;
  c.body.roll_inertia_kg_m2 = 500.0;
  c.front.anti_roll_bar_n_m = 10e3;
  return c;
}

std::vector<Corner> CornersOf(const RoadSimulatorConfig& c) {
  const double a = c.body.cg_to_front_axle_m, b = c.body.cg_to_rear_axle_m;
  if (c.layout == VehicleLayout::kHalfCar) {
    return {{"front", true, a, 0.0, -1}, {"rear", false, -b, 0.0, -1}};
  }
  const double tf = 0.5 * c.front.track_m, tr = 0.5 * c.rear.track_m;
  return {{"front_left", true, a, tf, 1},
          {"front_right", true, a, -tf, 0},
          {"rear_left", false, -b, tr, 3},
          {"rear_right", false, -b, -tr, 2}};
}

double StaticSpringLoad(const RoadSimulatorConfig& c, const Corner& corner) {
  const double a = c.body.cg_to_front_axle_m, b = c.body.cg_to_rear_axle_m;
  const double axle_share = corner.front ? b / (a + b) : a / (a + b);
  const double wheels = c.layout == VehicleLayout::kFullCar ? 2.0 : 1.0;
  return c.body.sprung_mass_kg * c.actuator.gravity_m_s2 * axle_share / wheels;
}

double StaticTyreLoad(const RoadSimulatorConfig& c, const Corner& corner) {
  const RoadSimulatorConfig::Axle& axle = corner.front ? c.front : c.rear;
  return StaticSpringLoad(c, corner) + axle.unsprung_mass_kg * c.actuator.gravity_m_s2;
}

double QuarterCarBodyFrequencyHz(const RoadSimulatorConfig& c, bool front) {
  const RoadSimulatorConfig::Axle& axle = front ? c.front : c.rear;
  const Corner corner{"", front, 0.0, 0.0, -1};
  const double m = StaticSpringLoad(c, corner) / c.actuator.gravity_m_s2;
  const double k =
      axle.spring_n_m * axle.tyre_stiffness_n_m / (axle.spring_n_m + axle.tyre_stiffness_n_m);
  return std::sqrt(k / m) / (2.0 * std::numbers::pi);
}

double QuarterCarWheelHopFrequencyHz(const RoadSimulatorConfig& c, bool front) {
  const RoadSimulatorConfig::Axle& axle = front ? c.front : c.rear;
  return std::sqrt((axle.spring_n_m + axle.tyre_stiffness_n_m) / axle.unsprung_mass_kg) /
         (2.0 * std::numbers::pi);
}

std::vector<VehicleMode> LinearVehicleModes(const RoadSimulatorConfig& c) {
  const std::vector<Corner> corners = CornersOf(c);
  const bool full = c.layout == VehicleLayout::kFullCar;
  const int nb = full ? 3 : 2;
  const int nc = static_cast<int>(corners.size());
  const int n = nb + nc;
  // Suspension deflections d = B q (d_i = z_u,i - z - x_i θ - y_i φ), stiffness Ks on d.
  Eigen::MatrixXd bmat = Eigen::MatrixXd::Zero(nc, n);
  Eigen::MatrixXd ks = Eigen::MatrixXd::Zero(nc, nc);
  Eigen::VectorXd mass(n);
  mass[0] = c.body.sprung_mass_kg;
  mass[1] = c.body.pitch_inertia_kg_m2;
  if (full) mass[2] = c.body.roll_inertia_kg_m2;
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < nc; ++i) {
    const Corner& corner = corners[static_cast<std::size_t>(i)];
    const RoadSimulatorConfig::Axle& axle = corner.front ? c.front : c.rear;
    bmat(i, 0) = -1.0;
    bmat(i, 1) = -corner.x_m;
    if (full) bmat(i, 2) = -corner.y_m;
    bmat(i, nb + i) = 1.0;
    ks(i, i) += axle.spring_n_m;
    if (corner.partner >= 0) {
      ks(i, i) += axle.anti_roll_bar_n_m;
      ks(i, corner.partner) -= axle.anti_roll_bar_n_m;
    }
    mass[nb + i] = axle.unsprung_mass_kg;
    k(nb + i, nb + i) += axle.tyre_stiffness_n_m;
  }
  k += bmat.transpose() * ks * bmat;
  const Eigen::VectorXd inv_sqrt_m = mass.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd scaled = inv_sqrt_m.asDiagonal() * k * inv_sqrt_m.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(scaled);
  std::vector<VehicleMode> modes;
  const char* body_names[3] = {"heave", "pitch", "roll"};
  for (int m = 0; m < n; ++m) {
    // In mass-scaled coordinates the squared components are the kinetic-energy shares.
    const Eigen::VectorXd share = eigen.eigenvectors().col(m).cwiseAbs2();
    Eigen::Index largest = 0;
    share.maxCoeff(&largest);
    VehicleMode mode;
    mode.name = largest < nb ? std::string(body_names[largest])
                             : "wheel_hop." + corners[static_cast<std::size_t>(largest - nb)].name;
    mode.frequency_hz = std::sqrt(std::max(eigen.eigenvalues()[m], 0.0)) / (2.0 * std::numbers::pi);
    modes.push_back(mode);
  }
  return modes;  // SelfAdjointEigenSolver sorts the eigenvalues increasing
}

}  // namespace rigloop::rig_sim
