// Reproduces Table 1 of the seed paper ("Advanced model structures applied to system
// identification of a servo-hydraulic test rig"): seven model structures identified on data
// of its numerical plant (eq. 10-12), one-step-ahead fits printed beside the paper's.
//
// Plant: z = L^-1{H(s) u(s)}, H(s) = 1/(s^2 + 10 s + (2 pi 30)^2) + 1/(s^2 + 2 s + (2 pi 80)^2),
//        y = 1e9 z^3, sampled at f_s = 500 Hz. Realised as two second-order ODEs
//        x1'' + 10 x1' + w1^2 x1 = u, x2'' + 2 x2' + w2^2 x2 = u, z = x1 + x2, integrated by
//        classical RK4 with 20 steps per sample (h = 1e-4 s; |h lambda| <= 0.05) from rest.
// Run 1 ("paper"): u(t) = sin(2 pi 60 t) evaluated continuously, 10 s, no noise; the models are
//        fitted and scored on the whole record (the paper gives no split).
// Run 2 ("noise"): u is band-limited uniform white noise (a fresh U(-1, 1) value held over
//        each sample period, seed 1), 20 s; fitted on the first half, scored on the second.
// Usage: paper_table1 [--csv DIR]   (DIR receives paper_sine.csv and paper_noise.csv)
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/fit_metrics.hpp"
#include "core/hammerstein_wiener.hpp"
#include "core/io_data.hpp"
#include "core/polynomial_estimation.hpp"
#include "core/polynomial_orders.hpp"
#include "core/state_space_subspace.hpp"

namespace {

using Eigen::VectorXd;

constexpr double kFs = 500.0;
constexpr int kSubsteps = 20;

// Integrates the plant for `samples` samples; u_of_t gives the continuous input.
void SimulatePlant(const std::function<double(double)>& u_of_t, int samples, VectorXd* u,
                   VectorXd* y) {
  const double w1 = 2.0 * std::numbers::pi * 30.0, w2 = 2.0 * std::numbers::pi * 80.0;
  const auto rhs = [&](double t, const Eigen::Vector4d& x) {
    const double v = u_of_t(t);
    return Eigen::Vector4d(x(1), v - 10.0 * x(1) - w1 * w1 * x(0), x(3),
                           v - 2.0 * x(3) - w2 * w2 * x(2));
  };
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  const double h = 1.0 / (kFs * kSubsteps);
  u->resize(samples);
  y->resize(samples);
  for (int k = 0; k < samples; ++k) {
    const double t0 = k / kFs;
    (*u)(k) = u_of_t(t0);
    const double z = x(0) + x(2);
    (*y)(k) = 1e9 * z * z * z;
    for (int j = 0; j < kSubsteps; ++j) {
      const double t = t0 + j * h;
      const Eigen::Vector4d k1 = rhs(t, x);
      const Eigen::Vector4d k2 = rhs(t + h / 2, x + h / 2 * k1);
      const Eigen::Vector4d k3 = rhs(t + h / 2, x + h / 2 * k2);
      const Eigen::Vector4d k4 = rhs(t + h, x + h * k3);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
  }
}

struct Row {
  std::string name;
  double paper = 0.0;  // Table 1, one-step "best fit" %
  double fit1 = 0.0, fit_sim = 0.0, r2 = 0.0;
  std::string note;
};

std::vector<Row> Table(const VectorXd& u_est, const VectorXd& y_est, const VectorXd& u_val,
                       const VectorXd& y_val) {
  using rigloop::core::PolynomialOrders;
  // Scale y to unit RMS for the estimators' numerics; fits are scale-free.
  const double scale = std::sqrt(y_est.squaredNorm() / static_cast<double>(y_est.size()));
  const VectorXd ye = y_est / scale, yv = y_val / scale;
  const rigloop::core::IoData est = rigloop::core::IoData::Siso(u_est, ye, 1.0 / kFs);
  std::vector<Row> rows;
  const auto score = [&](Row r, const VectorXd& pred1, const VectorXd& sim) {
    r.fit1 = rigloop::core::FitPercent(yv, pred1);
    r.fit_sim = rigloop::core::FitPercent(yv, sim);
    r.r2 = 100.0 * rigloop::core::PaperRSquared(yv, pred1);
    rows.push_back(r);
  };
  const auto poly = [&](const std::string& name, double paper, const PolynomialOrders& o) {
    const auto e = rigloop::core::EstimatePem(est, o);
    const Eigen::MatrixXd uv = u_val;
    score({name, paper, 0, 0, 0, rigloop::core::ToString(e.summary.status)},
          e.model.Predict(yv, uv, 1),
          e.model.Predict(yv, uv, rigloop::core::PolynomialModel::kInfiniteHorizon));
  };
  poly("ARX(4,3,1)", 32, PolynomialOrders::Arx(4, 3, 1));
  poly("ARX(10,6,1)", 71, PolynomialOrders::Arx(10, 6, 1));
  poly("OE(3,4,1)", 64, PolynomialOrders::Oe(3, 4, 1));
  poly("BJ(4,2,8,4,1)", 84, PolynomialOrders::Bj(4, 2, 8, 4, 1));
  {
    rigloop::core::SubspaceOptions o;
    o.order = 12;
    const auto r = rigloop::core::EstimateSubspace(u_est, ye, o, 1.0 / kFs);
    rigloop::core::StateSpaceModel m = r.model;
    // x0 fitted on the scoring record is part of the fit, as in MATLAB compare; keep the
    // estimation x0 when scoring the same record, zero otherwise.
    if (u_val.size() != u_est.size() || u_val != u_est) m.set_x0(VectorXd::Zero(m.order()));
    score({"SSIF(12)", 82, 0, 0, 0, rigloop::core::ToString(r.status)},
          m.Predict(u_val, yv, 1).col(0), m.Simulate(u_val).col(0));
  }
  poly("BJ(3,2,8,4,1)", 87, PolynomialOrders::Bj(3, 2, 8, 4, 1));
  {
    rigloop::core::HammersteinWienerOptions o;
    o.nb = 3;
    o.nf = 4;
    o.nk = 1;
    o.output = rigloop::core::ParseNonlinearity("sigmoid:10");
    const auto r = rigloop::core::EstimateHammersteinWiener(u_est, ye, o, 1.0 / kFs);
    const VectorXd sim = r.model.Simulate(u_val);
    score({"HW (4,3,1)-sized, sigmoid:10 out", 75, 0, 0, 0, ToString(r.summary.status)}, sim,
          sim);
  }
  return rows;
}

void Print(const char* title, const std::vector<Row>& rows) {
  std::printf("\n%s\n", title);
  std::printf("%-34s %9s %11s %10s %9s  %s\n", "model", "paper %", "fit 1-step", "fit sim",
              "R2 1-st", "status");
  for (const Row& r : rows) {
    std::printf("%-34s %9.0f %11.1f %10.1f %9.1f  %s\n", r.name.c_str(), r.paper, r.fit1,
                r.fit_sim, r.r2, r.note.c_str());
  }
}

void WriteCsv(const std::string& path, const VectorXd& u, const VectorXd& y) {
  std::ofstream out(path);
  out << "t,u,y\n";
  out.precision(10);
  for (Eigen::Index k = 0; k < u.size(); ++k) out << k / kFs << "," << u(k) << "," << y(k) << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv_dir;
  if (argc == 3 && std::string(argv[1]) == "--csv") csv_dir = argv[2];

  VectorXd u1, y1;
  SimulatePlant([](double t) { return std::sin(2.0 * std::numbers::pi * 60.0 * t); },
                static_cast<int>(10 * kFs), &u1, &y1);
  Print("Run 1: u = sin(2 pi 60 t), 10 s from rest, no noise; fitted and scored on all 5000 "
        "samples",
        Table(u1, y1, u1, y1));

  std::mt19937 rng(1);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const int n2 = static_cast<int>(20 * kFs);
  std::vector<double> held(static_cast<std::size_t>(n2) + 1);
  for (double& v : held) v = uni(rng);
  VectorXd u2, y2;
  SimulatePlant(
      [&](double t) {
        const auto k = static_cast<std::size_t>(std::floor(t * kFs + 1e-9));
        return held[std::min(k, held.size() - 1)];
      },
      n2, &u2, &y2);
  const int half = n2 / 2;
  Print("Run 2: band-limited uniform white noise (ZOH at 500 Hz), 20 s; fitted on the first "
        "10 s, scored on the last 10 s",
        Table(u2.head(half), y2.head(half), u2.tail(n2 - half), y2.tail(n2 - half)));
  if (!csv_dir.empty()) {
    WriteCsv(csv_dir + "/paper_sine.csv", u1, y1);
    WriteCsv(csv_dir + "/paper_noise.csv", u2, y2);
  }
  return 0;
}
