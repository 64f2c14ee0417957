#include "services/campaign/identifier_port.hpp"

#include <memory>
#include <stdexcept>

#include "core/polynomial_model.hpp"
#include "core/state_space_model.hpp"

namespace rigloop::services {

correction::FrequencyResponseFn ModelFrequencyResponse(const ModelCoefficients& coefficients) {
  switch (coefficients.kind) {
    case ModelCoefficients::Kind::kPolynomial: {
      auto model = std::make_shared<core::PolynomialModel>(core::PolynomialModel::Siso(
          coefficients.a, coefficients.b, coefficients.c, coefficients.d, coefficients.f,
          coefficients.nk, coefficients.ts));
      return [model](const Eigen::VectorXd& omega) { return model->FrequencyResponseG(omega); };
    }
    case ModelCoefficients::Kind::kStateSpace: {
      if (coefficients.ss_b.cols() != 1 || coefficients.ss_c.rows() != 1) {
        throw std::invalid_argument("the corrector needs a single-input single-output model");
      }
      auto model = std::make_shared<core::StateSpaceModel>(
          coefficients.ss_a, coefficients.ss_b, coefficients.ss_c, coefficients.ss_d,
          coefficients.ss_k, coefficients.x0, coefficients.ts);
      return [model](const Eigen::VectorXd& omega) { return model->FrequencyResponseG(omega); };
    }
    case ModelCoefficients::Kind::kNone:
      break;
  }
  throw std::invalid_argument("the model has no coefficients to build G from");
}

}  // namespace rigloop::services
