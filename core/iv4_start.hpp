// The IV4 of EstimateIv4 as a start for the prediction-error minimisation only: the same four
// stages, with the least squares and the instrument sums by the normal equations from lagged
// correlations. Internal to the polynomial estimators.
#pragma once

#include "core/estimation_result.hpp"
#include "core/io_data.hpp"
#include "core/polynomial_model.hpp"
#include "core/polynomial_orders.hpp"

namespace rigloop::core {

// A y = sum_i B_i u_i(t - nk_i) + w by Ljung's four-stage IV (Ljung 1999, sec. 15.3), as
// EstimateIv4: ARX, IV with instruments from the ARX model's noise-free simulation, an AR
// model L of order na + sum(nb) of the equation error, IV on data prefiltered by L. Here the
// two least squares use StartLeastSquares (block_least_squares.hpp: normal equations, QR when
// ill-conditioned) and the instrument matrix sum zeta phi^T comes from LaggedGram, so the
// coefficients agree with EstimateIv4's to rounding, not bit for bit; no covariance or loss is
// computed. A start only has to lie in the basin of the optimum. EstimateIv4 stays the public
// estimator. @pre orders are ARX orders (nc = nd = nf = 0) valid for data, data.ny() == 1 and
// data already checked for excitation (the PEM does that once).
// @throws EstimationStopped when *stop is set (read once per block of samples).
PolynomialModel Iv4Start(const IoData& data, const PolynomialOrders& orders,
                         const StopFlag* stop = nullptr);

}  // namespace rigloop::core
