// Two campaign summaries (summary.json, rigloop.campaign/2) compared field by field: every
// number bit for bit (the resume promise is the uninterrupted run's result exactly, and both
// are written with 17 significant digits), every text and flag equal, the same members in the
// same order; wall and processor times (`wall_s`, a fit's `cpu_s`, `timing_s`, and a multi-channel summary's
// `wall_time_s`) are the only fields left out.
#pragma once

#include <cstring>
#include <string>
#include <vector>

#include "services/io/json_reader.hpp"

namespace rigloop::testing {

inline bool WallTime(const std::string& key) {
  return key == "wall_s" || key == "cpu_s" || key == "timing_s" || key == "wall_time_s";
}

// The first difference between `a` and `b` below `path` ("iterations[2].gain: 0.5 vs 0.25"), or
// "" when there is none.
inline std::string SummaryDifference(const services::io::JsonValue& a,
                                     const services::io::JsonValue& b,
                                     const std::string& path = "") {
  using Type = services::io::JsonValue::Type;
  if (a.type() != b.type()) return path + ": of another type";
  switch (a.type()) {
    case Type::kNull:
      return {};
    case Type::kBool:
      return a.Bool() == b.Bool() ? std::string() : path + ": flags differ";
    case Type::kString:
      return a.Text() == b.Text() ? std::string() : path + ": '" + a.Text() + "' vs '" + b.Text() + "'";
    case Type::kNumber: {
      const double x = a.Number(), y = b.Number();
      return std::memcmp(&x, &y, sizeof x) == 0
                 ? std::string()
                 : path + ": " + std::to_string(x) + " vs " + std::to_string(y) + " (not bit for bit)";
    }
    case Type::kArray: {
      if (a.items().size() != b.items().size()) return path + ": arrays differ in length";
      for (std::size_t i = 0; i < a.items().size(); ++i) {
        const std::string d =
            SummaryDifference(a.items()[i], b.items()[i], path + "[" + std::to_string(i) + "]");
        if (!d.empty()) return d;
      }
      return {};
    }
    case Type::kObject: {
      std::vector<std::pair<std::string, const services::io::JsonValue*>> x, y;
      for (const auto& [key, value] : a.members()) {
        if (!WallTime(key)) x.emplace_back(key, &value);
      }
      for (const auto& [key, value] : b.members()) {
        if (!WallTime(key)) y.emplace_back(key, &value);
      }
      if (x.size() != y.size()) return path + ": objects differ in their members";
      for (std::size_t i = 0; i < x.size(); ++i) {
        if (x[i].first != y[i].first) return path + ": member '" + x[i].first + "' vs '" + y[i].first + "'";
        const std::string d = SummaryDifference(*x[i].second, *y[i].second,
                                                path.empty() ? x[i].first : path + "." + x[i].first);
        if (!d.empty()) return d;
      }
      return {};
    }
  }
  return {};
}

inline std::string SummaryDifference(const std::string& a, const std::string& b) {
  return SummaryDifference(services::io::ParseJson(a), services::io::ParseJson(b));
}

}  // namespace rigloop::testing
