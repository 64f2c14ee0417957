// The text form of a model structure, as `rigloop identify --model` and a campaign's candidates
// take it: "family:n1,n2,...[,key=value,...]" — orders (non-negative integers) first, then the
// family's options, e.g. bj:3,3,4,4,1, ss:8,horizon=15, hw:2,2,1,in=sat. The grammar only:
// which families exist and what their orders mean is the registry's (core/model_family.hpp).
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace rigloop::core {

struct ModelSpec {
  std::string text;         // as given, e.g. "bj:3,3,4,4,1"
  std::string family;       // "bj"
  std::vector<int> orders;  // {3, 3, 4, 4, 1}
  // key=value fields after the orders, in the order given (ss:8,horizon=15 -> {horizon, 15}).
  std::vector<std::pair<std::string, std::string>> options;
};

// Splits `text`. Does not check the family or the number of orders.
// @throws std::invalid_argument "malformed model spec 'TEXT': WHY (expected FAMILY:N,N,...
//         e.g. bj:3,3,4,4,1)" for a missing family, no fields, an order that is not a
//         non-negative int, an option without a key, or an order after an option.
ModelSpec ParseModelSpec(std::string_view text);

}  // namespace rigloop::core
