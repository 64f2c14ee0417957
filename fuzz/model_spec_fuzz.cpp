// libFuzzer target: the model spec grammar of `rigloop identify` and of a campaign's candidates
// (core/model_family.hpp): ParseModelSpec, FindModelFamily, and the family's check without data
// and against estimation data of two shapes (one SISO, one 2x2), which is what runs before
// anything is fitted. Any input must pass or throw std::invalid_argument.
#include <cstddef>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include "core/io_data.hpp"
#include "core/model_family.hpp"

namespace {

Eigen::MatrixXd Noise(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = normal(rng);
  return m;
}

const rigloop::core::IoData& Siso() {
  static const rigloop::core::IoData data(Noise(400, 1, 1), Noise(400, 1, 2), 1e-3);
  return data;
}

const rigloop::core::IoData& Mimo() {
  static const rigloop::core::IoData data(Noise(300, 2, 3), Noise(300, 2, 4), 1e-3);
  return data;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  using namespace rigloop::core;
  try {
    const ModelSpec spec = ParseModelSpec(text);
    const ModelFamily& family = FindModelFamily(spec);
    // The spec alone (a campaign's settings), then against data of either shape.
    for (const DataShape& shape : {DataShape{}, DataShape::Of(Siso()), DataShape::Of(Mimo())}) {
      try {
        family.check(spec, shape);
      } catch (const std::invalid_argument&) {
      }
    }
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
