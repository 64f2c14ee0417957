#include "core/model_family.hpp"

#include <stdexcept>

namespace rigloop::core {

const std::vector<ModelFamily>& ModelFamilies() {
  static const std::vector<ModelFamily> families = [] {
    std::vector<ModelFamily> all = PolynomialModelFamilies();
    for (ModelFamily& f : StateSpaceModelFamilies()) all.push_back(std::move(f));
    return all;
  }();
  return families;
}

std::string ModelFamilyUsages(std::string_view separator) {
  std::string list;
  for (const ModelFamily& f : ModelFamilies()) {
    if (!list.empty()) list += separator;
    list += f.usage;
  }
  return list;
}

const ModelFamily& FindModelFamily(const ModelSpec& spec) {
  for (const ModelFamily& f : ModelFamilies()) {
    if (f.name != spec.family) continue;
    if (f.order_count != 0 && !spec.options.empty()) {
      throw std::invalid_argument("model spec '" + spec.text + "' takes no key=value options (" +
                                  f.usage + ")");
    }
    if (f.order_count != 0 && spec.orders.size() != f.order_count) {
      throw std::invalid_argument("model spec '" + spec.text + "' needs " +
                                  std::to_string(f.order_count) + " orders (" + f.usage + ")");
    }
    return f;
  }
  throw std::invalid_argument("unknown model family '" + spec.family + "' in '" + spec.text +
                              "' (known: " + ModelFamilyUsages() + ")");
}

ModelSpec CheckModelSpec(std::string_view text, const DataShape& shape) {
  ModelSpec spec = ParseModelSpec(text);
  const ModelFamily& family = FindModelFamily(spec);
  if (shape.outputs > 1 && !family.multi_output) {
    throw std::invalid_argument("model '" + spec.text + "' is single-output but the data have " +
                                std::to_string(shape.outputs) +
                                " output columns (several outputs: ss:, ssest:)");
  }
  family.check(spec, shape);
  return spec;
}

}  // namespace rigloop::core
