#include "tests/state_space_test_data.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace rigloop::testing {
namespace {

std::vector<double> ParseNumbers(const std::string& line) {
  std::vector<double> out;
  std::istringstream is(line);
  std::string tok;
  while (is >> tok) {
    try {
      std::size_t used = 0;
      const double v = std::stod(tok, &used);
      if (used != tok.size()) return {};
      out.push_back(v);
    } catch (const std::exception&) {
      return {};
    }
  }
  return out;
}

}  // namespace

Eigen::MatrixXd ReadNumericCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    rows.push_back(ParseNumbers(line));
  }
  if (rows.empty()) throw std::runtime_error("no rows in " + path);
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()),
                    static_cast<Eigen::Index>(rows[0].size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t j = 0; j < rows[0].size(); ++j) {
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i].at(j);
    }
  }
  return m;
}

Eigen::MatrixXd ReadDiaryMatrix(const std::string& path, const std::string& name) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t first = line.find_first_not_of(" \t");
    const std::size_t last = line.find_last_not_of(" \t\r");
    if (first != std::string::npos && line.substr(first, last - first + 1) == name + " =") break;
  }
  std::vector<std::vector<std::vector<double>>> blocks(1);
  while (std::getline(in, line)) {
    if (line.find("Columns") != std::string::npos) {
      if (!blocks.back().empty()) blocks.emplace_back();
      continue;
    }
    const std::vector<double> nums = ParseNumbers(line);
    if (nums.empty()) {
      const bool blank = line.find_first_not_of(" \t\r") == std::string::npos;
      if (blank) continue;
      break;  // the next statement
    }
    blocks.back().push_back(nums);
  }
  const std::size_t rows = blocks[0].size();
  Eigen::Index cols = 0;
  for (const auto& b : blocks) cols += static_cast<Eigen::Index>(b.at(0).size());
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows), cols);
  Eigen::Index c0 = 0;
  for (const auto& b : blocks) {
    for (std::size_t i = 0; i < rows; ++i) {
      for (std::size_t j = 0; j < b[i].size(); ++j) {
        m(static_cast<Eigen::Index>(i), c0 + static_cast<Eigen::Index>(j)) = b[i][j];
      }
    }
    c0 += static_cast<Eigen::Index>(b[0].size());
  }
  return m;
}

Eigen::VectorXd ReadResNumbers(const std::string& path, const std::string& heading,
                               int count) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find(heading) != std::string::npos) break;
  }
  std::vector<double> values;
  while (static_cast<int>(values.size()) < count && std::getline(in, line)) {
    const std::vector<double> nums = ParseNumbers(line);
    values.insert(values.end(), nums.begin(), nums.end());
  }
  values.resize(static_cast<std::size_t>(count));
  return Eigen::Map<Eigen::VectorXd>(values.data(), count);
}

double WorstRelativePoleError(const Eigen::VectorXcd& expected, const Eigen::VectorXcd& actual) {
  std::vector<bool> used_e(static_cast<std::size_t>(expected.size()), false);
  std::vector<bool> used_a(static_cast<std::size_t>(actual.size()), false);
  double worst = 0.0;
  for (Eigen::Index round = 0; round < std::min(expected.size(), actual.size()); ++round) {
    double best = 1e300;
    Eigen::Index bi = -1, bj = -1;
    for (Eigen::Index i = 0; i < expected.size(); ++i) {
      if (used_e[static_cast<std::size_t>(i)]) continue;
      for (Eigen::Index j = 0; j < actual.size(); ++j) {
        if (used_a[static_cast<std::size_t>(j)]) continue;
        const double dist = std::abs(expected(i) - actual(j));
        if (dist < best) {
          best = dist;
          bi = i;
          bj = j;
        }
      }
    }
    used_e[static_cast<std::size_t>(bi)] = true;
    used_a[static_cast<std::size_t>(bj)] = true;
    worst = std::max(worst, best / std::abs(expected(bi)));
  }
  if (actual.size() < expected.size()) return 1e300;
  return worst;
}

Eigen::MatrixXd GaussianNoise(std::mt19937* rng, Eigen::Index n, Eigen::Index cols,
                              double sigma) {
  std::normal_distribution<double> dist(0.0, sigma);
  Eigen::MatrixXd m(n, cols);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = dist(*rng);
  }
  return m;
}

void SimulateInnovations(const core::StateSpaceModel& model, Eigen::Index n, double sigma_e,
                         unsigned seed, Eigen::MatrixXd* u, Eigen::MatrixXd* y) {
  using Eigen::MatrixXd;
  std::mt19937 rng(seed);
  *u = GaussianNoise(&rng, n, model.nu(), 1.0);
  const MatrixXd e = GaussianNoise(&rng, n, model.ny(), sigma_e);
  // Augmented input [u e] through (A, [B K], C, [D I]).
  MatrixXd b_aug(model.order(), model.nu() + model.ny());
  b_aug << model.b(), model.k();
  MatrixXd d_aug(model.ny(), model.nu() + model.ny());
  d_aug << model.d(), MatrixXd::Identity(model.ny(), model.ny());
  MatrixXd ue(n, model.nu() + model.ny());
  ue << *u, e;
  *y = core::StateSpaceModel(model.a(), b_aug, model.c(), d_aug).Simulate(ue);
}

}  // namespace rigloop::testing
