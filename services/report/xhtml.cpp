#include "services/report/xhtml.hpp"

#include <cstdio>

#include "services/report/svg_plot.hpp"

namespace rigloop::services::report {

std::string Fmt(const char* format, double v) {
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

std::string Exact(double v) { return Fmt("%.17g", v); }

std::string Figure(const std::string& id, const std::string& title, const std::string& body,
                   const std::string& caption) {
  return "<figure id=\"" + id + "\"><h2>" + XmlEscape(title) + "</h2>" + body + "<figcaption>" +
         XmlEscape(caption) + "</figcaption></figure>\n";
}

std::string Missing(const std::string& what) {
  return "<p class=\"missing\">Not available: " + XmlEscape(what) + "</p>";
}

std::string Row(const std::string& label, const std::string& text, const std::string& key,
                std::optional<double> value) {
  std::string cell = "<td";
  if (!key.empty()) cell += " data-key=\"" + XmlEscape(key) + "\"";
  if (value) cell += " data-value=\"" + Exact(*value) + "\"";
  return "<tr><th>" + XmlEscape(label) + "</th>" + cell + ">" + XmlEscape(text) + "</td></tr>";
}

}  // namespace rigloop::services::report
