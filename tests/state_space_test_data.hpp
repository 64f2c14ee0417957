// Test helpers for the state-space tests: a numeric CSV reader, the SLICOT reference files, a
// seeded simulator of known innovations-form systems and a pole matcher.
#pragma once

#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/state_space_model.hpp"

namespace rigloop::testing {

// All numeric columns of a CSV with one header row (N x columns).
Eigen::MatrixXd ReadNumericCsv(const std::string& path);

// The matrix printed as `name =` in an Octave/MATLAB diary file (with "Columns i through j"
// blocks), or the numbers after a heading line containing `heading` in a SLICOT .res file.
Eigen::MatrixXd ReadDiaryMatrix(const std::string& path, const std::string& name);
Eigen::VectorXd ReadResNumbers(const std::string& path, const std::string& heading,
                               int count);

// Largest relative distance |p_i - q_match(i)| / |p_i| after matching each expected pole to a
// distinct nearest actual pole (greedy, closest pairs first).
double WorstRelativePoleError(const Eigen::VectorXcd& expected, const Eigen::VectorXcd& actual);

// Gaussian white noise, N x cols, standard deviation sigma.
Eigen::MatrixXd GaussianNoise(std::mt19937* rng, Eigen::Index n, Eigen::Index cols,
                              double sigma);

// n samples of y = G u + H e from the innovations model (A, B, C, D, K): x_{t+1} = A x_t + B u_t
// + K e_t, y_t = C x_t + D u_t + e_t from x_0 = 0, with white u (std 1) and e (std sigma_e),
// both drawn from one std::mt19937 seeded with `seed` (u first, then e). u is n x nu, y n x ny.
void SimulateInnovations(const core::StateSpaceModel& model, Eigen::Index n, double sigma_e,
                         unsigned seed, Eigen::MatrixXd* u, Eigen::MatrixXd* y);

}  // namespace rigloop::testing
