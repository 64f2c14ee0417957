// Validation RMSE of linear (subspace, OE) and Hammerstein-Wiener models on two nonlinear
// benchmarks, with the official splits recorded in the data sidecars (tests/data/*.json):
//   wh2009: data[5200:184000], first 100000 train, remaining 78800 test;
//   silverbox_snls80mv: train = first 75% of the multisine [40650:127400], tests
//     arrow_full = [100:40575] and arrow_no_extrapolation = its first 32000 samples.
// RMSE in mV of the free-run simulation from rest, skipping the first 50 test samples.
// Usage: nonlinear_benchmarks DATA_DIR
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/hammerstein_wiener.hpp"
#include "core/io_data.hpp"
#include "core/polynomial_estimation.hpp"
#include "core/polynomial_orders.hpp"
#include "core/state_space_subspace.hpp"

namespace {

using Eigen::VectorXd;

bool ReadUy(const std::string& path, VectorXd* u, VectorXd* y) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  std::getline(in, line);
  std::vector<double> uu, yy;
  while (std::getline(in, line)) {
    const auto comma = line.find(',');
    if (comma == std::string::npos) continue;
    uu.push_back(std::stod(line.substr(0, comma)));
    yy.push_back(std::stod(line.substr(comma + 1)));
  }
  *u = Eigen::Map<VectorXd>(uu.data(), static_cast<Eigen::Index>(uu.size()));
  *y = Eigen::Map<VectorXd>(yy.data(), static_cast<Eigen::Index>(yy.size()));
  return true;
}

double RmseMv(const VectorXd& y, const VectorXd& yhat) {
  const Eigen::Index skip = 50;
  const VectorXd e = (y - yhat).tail(y.size() - skip);
  return 1e3 * std::sqrt(e.squaredNorm() / static_cast<double>(e.size()));
}

struct Test {
  std::string name;
  VectorXd u, y;
};

using Simulator = std::function<VectorXd(const VectorXd&)>;

void Report(const std::string& model, const Simulator& sim, const std::vector<Test>& tests) {
  std::printf("  %-36s", model.c_str());
  for (const Test& t : tests) std::printf("  %s %8.2f mV", t.name.c_str(), RmseMv(t.y, sim(t.u)));
  std::printf("\n");
  std::fflush(stdout);
}

void Run(const std::string& title, const VectorXd& u, const VectorXd& y,
         const std::vector<Test>& tests, double ts) {
  std::printf("%s (train %ld samples)\n", title.c_str(), static_cast<long>(u.size()));
  for (int n : {4, 6, 8, 10}) {
    rigloop::core::SubspaceOptions o;
    o.order = n;
    o.feedthrough = true;
    const auto r = rigloop::core::EstimateSubspace(u, y, o, ts);
    rigloop::core::StateSpaceModel m = r.model;
    m.set_x0(VectorXd::Zero(n));
    Report("ss:" + std::to_string(n) + ",feedthrough=1",
           [&](const VectorXd& x) { return VectorXd(m.Simulate(x).col(0)); }, tests);
  }
  {
    const auto est = rigloop::core::IoData::Siso(u, y, ts);
    const auto e = rigloop::core::EstimatePem(est, rigloop::core::PolynomialOrders::Oe(7, 6, 0));
    Report("oe:7,6,0", [&](const VectorXd& x) { return e.model.Simulate(x); }, tests);
  }
  for (const char* out : {"poly:3", "sigmoid:5"}) {
    rigloop::core::HammersteinWienerOptions o;
    o.nb = 7;
    o.nf = 6;
    o.nk = 0;
    o.output = rigloop::core::ParseNonlinearity(out);
    const auto r = rigloop::core::EstimateHammersteinWiener(u, y, o, ts);
    Report(std::string("hw:7,6,0,out=") + out,
           [&](const VectorXd& x) { return r.model.Simulate(x); }, tests);
  }
  {
    rigloop::core::HammersteinWienerOptions o;
    o.nb = 7;
    o.nf = 6;
    o.nk = 0;
    o.input = rigloop::core::ParseNonlinearity("poly:3");
    o.output = rigloop::core::ParseNonlinearity("poly:3");
    const auto r = rigloop::core::EstimateHammersteinWiener(u, y, o, ts);
    Report("hw:7,6,0,in=poly:3,out=poly:3",
           [&](const VectorXd& x) { return r.model.Simulate(x); }, tests);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: nonlinear_benchmarks DATA_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  VectorXd u, y;
  if (!ReadUy(dir + "/wh2009.csv", &u, &y)) {
    std::fprintf(stderr, "cannot read %s/wh2009.csv\n", dir.c_str());
    return 2;
  }
  Run("wh2009", u.segment(5200, 100000), y.segment(5200, 100000),
      {{"test", u.segment(105200, 78800), y.segment(105200, 78800)}}, 1.0 / 51200);
  if (!ReadUy(dir + "/silverbox_snls80mv.csv", &u, &y)) {
    std::fprintf(stderr, "cannot read %s/silverbox_snls80mv.csv\n", dir.c_str());
    return 2;
  }
  const Eigen::Index ms0 = 40650, ms_len = 127400 - 40650;
  const Eigen::Index train = ms_len * 3 / 4;
  Run("silverbox", u.segment(ms0, train), y.segment(ms0, train),
      {{"arrow_full", u.segment(100, 40475), y.segment(100, 40475)},
       {"arrow_no_extrap", u.segment(100, 32000), y.segment(100, 32000)},
       {"multisine_test", u.segment(ms0 + train, ms_len - train),
        y.segment(ms0 + train, ms_len - train)}},
      0.0016384041943147375);
  return 0;
}
