// The XHTML pieces both campaign reports (campaign_report, multi_channel_report) are made of: a
// figure with its caption, a "Not available" line, a table row whose cell carries the exact
// value for tools that read the report (data-key, data-value at 17 digits).
#pragma once

#include <optional>
#include <string>

namespace rigloop::services::report {

// `v` through printf's `format` (one double conversion, e.g. "%.3g").
std::string Fmt(const char* format, double v);
// `v` at 17 significant digits: the value read back bit for bit.
std::string Exact(double v);
// <figure id=ID><h2>TITLE</h2>BODY<figcaption>CAPTION</figcaption></figure>; BODY is markup,
// TITLE and CAPTION text.
std::string Figure(const std::string& id, const std::string& title, const std::string& body,
                   const std::string& caption);
// <p class="missing">Not available: WHAT</p>
std::string Missing(const std::string& what);
// <tr><th>LABEL</th><td data-key=KEY data-value=VALUE>TEXT</td></tr>, the attributes when given.
std::string Row(const std::string& label, const std::string& text, const std::string& key = "",
                std::optional<double> value = std::nullopt);

}  // namespace rigloop::services::report
