#include "services/cli/model_spec.hpp"

#include "services/cli/identify_state_space.hpp"

#include <charconv>
#include <stdexcept>

namespace rigloop::services::cli {
namespace {

std::string KnownUsages() {
  std::string list;
  for (const ModelFamily& f : ModelFamilies()) list += (list.empty() ? "" : ", ") + f.usage;
  return list;
}

}  // namespace

ModelSpec ParseModelSpec(const std::string& text) {
  auto malformed = [&text](const std::string& why) {
    return std::invalid_argument("malformed model spec '" + text + "': " + why +
                                 " (expected FAMILY:N,N,... e.g. bj:3,3,4,4,1)");
  };
  const auto colon = text.find(':');
  if (colon == std::string::npos || colon == 0) throw malformed("no 'family:' prefix");
  ModelSpec spec;
  spec.text = text;
  spec.family = text.substr(0, colon);
  std::string_view rest(text);
  rest.remove_prefix(colon + 1);
  if (rest.empty()) throw malformed("no orders after ':'");
  while (true) {
    const auto comma = rest.find(',');
    const std::string_view field = rest.substr(0, comma);
    if (field.find('=') != std::string_view::npos) {
      // key=value options (ss:8,horizon=15; hw:..,in=sat): the family parses spec.text itself.
      spec.has_options = true;
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
      continue;
    }
    int value = 0;
    const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (field.empty() || ec != std::errc() || ptr != field.data() + field.size() || value < 0) {
      throw malformed("'" + std::string(field) + "' is not a non-negative integer");
    }
    spec.orders.push_back(value);
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return spec;
}

const std::vector<ModelFamily>& ModelFamilies() {
  // Add other families here (e.g. state-space ss:/ssest:, Hammerstein-Wiener hw:).
  static const std::vector<ModelFamily> families = [] {
    std::vector<ModelFamily> all = PolynomialModelFamilies();
    for (ModelFamily& f : StateSpaceModelFamilies()) all.push_back(std::move(f));
    return all;
  }();
  return families;
}

const ModelFamily& FindModelFamily(const ModelSpec& spec) {
  for (const ModelFamily& f : ModelFamilies()) {
    if (f.name != spec.family) continue;
    if (f.order_count != 0 && spec.has_options) {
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
                              "' (known: " + KnownUsages() + ")");
}

}  // namespace rigloop::services::cli
