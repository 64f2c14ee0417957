#include "core/model_spec.hpp"

#include <charconv>
#include <stdexcept>

namespace rigloop::core {

ModelSpec ParseModelSpec(std::string_view text) {
  const auto malformed = [text](const std::string& why) {
    return std::invalid_argument("malformed model spec '" + std::string(text) + "': " + why +
                                 " (expected FAMILY:N,N,... e.g. bj:3,3,4,4,1)");
  };
  const std::size_t colon = text.find(':');
  if (colon == std::string_view::npos || colon == 0) throw malformed("no 'family:' prefix");
  ModelSpec spec;
  spec.text = std::string(text);
  spec.family = std::string(text.substr(0, colon));
  std::string_view rest = text.substr(colon + 1);
  if (rest.empty()) throw malformed("no orders after ':'");
  while (true) {
    const std::size_t comma = rest.find(',');
    const std::string_view field = rest.substr(0, comma);
    const std::size_t eq = field.find('=');
    if (eq != std::string_view::npos) {
      if (eq == 0) throw malformed("option '" + std::string(field) + "' has no key");
      spec.options.emplace_back(std::string(field.substr(0, eq)),
                                std::string(field.substr(eq + 1)));
    } else {
      if (!spec.options.empty()) {
        throw malformed("order '" + std::string(field) + "' after an option (orders come first)");
      }
      int value = 0;
      const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
      if (field.empty() || ec != std::errc() || ptr != field.data() + field.size() || value < 0) {
        throw malformed("'" + std::string(field) + "' is not a non-negative integer");
      }
      spec.orders.push_back(value);
    }
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return spec;
}

}  // namespace rigloop::core
