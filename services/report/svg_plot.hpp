// Line plots as inline SVG for the campaign report: axes with ticks and units, a legend, linear
// or log scales, horizontal reference lines. Long series are decimated for drawing only (the
// minimum and maximum of each of `max_points / 2` buckets, so peaks stay visible); whatever the
// report computes uses the full signals. Output is well-formed XML (SVG in the SVG namespace).
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rigloop::services::report {

struct PlotSeries {
  std::string name;    // legend text
  Eigen::VectorXd x, y;
  std::string color = "#1f77b4";
  bool markers = false;  // points only (no line), e.g. iterations, rolled-back marks
  bool dashed = false;
};

struct PlotLine {  // a horizontal line y = value across the plot (a limit, a tolerance)
  double value = 0.0;
  std::string label;
  std::string color = "#d62728";
};

struct PlotOptions {
  std::string x_label;  // with its unit: "time (s)"
  std::string y_label;
  bool log_x = false, log_y = false;
  int width = 900, height = 260;  // px
  // Axis ranges; NaN: from the data (and the lines).
  double x_min = std::numeric_limits<double>::quiet_NaN(), x_max = std::numeric_limits<double>::quiet_NaN();
  double y_min = std::numeric_limits<double>::quiet_NaN(), y_max = std::numeric_limits<double>::quiet_NaN();
  std::vector<PlotLine> lines;
  int max_points = 1200;  // per series, drawn
};

// The SVG element. Non-finite points (and non-positive ones on a log axis) are skipped.
std::string RenderSvgPlot(const PlotOptions& options, const std::vector<PlotSeries>& series);

// The indices min/max-decimation keeps of y (in order), at most about max_points of them.
std::vector<Eigen::Index> DecimationIndices(const Eigen::Ref<const Eigen::VectorXd>& y, int max_points);

// Text with &, <, >, " escaped for XML.
std::string XmlEscape(const std::string& text);

}  // namespace rigloop::services::report
