#include "services/report/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace rigloop::services::report {
namespace {

constexpr double kLeft = 70, kRight = 20, kTop = 14, kBottom = 42;

std::string Num(double v) {  // a coordinate, 0.1 px
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

std::string Tick(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", std::abs(v) < 1e-300 ? 0.0 : v);
  return b;
}

struct Axis {
  double lo, hi;
  bool log;
  double a, b;  // pixel = a + b * t(v)
  double T(double v) const { return log ? std::log10(v) : v; }
  double Px(double v) const { return a + b * (T(v) - T(lo)); }
};

// Ticks at 1, 2, 5 x 10^k for a linear axis, at decades for a log one.
std::vector<double> Ticks(double lo, double hi, bool log) {
  std::vector<double> ticks;
  if (log) {
    // Every decade up to 8 of them, else every k-th so that about six stay readable.
    const double first = std::floor(std::log10(lo)), last = std::ceil(std::log10(hi));
    const double step = last - first > 8 ? std::ceil((last - first) / 6) : 1;
    for (double e = first; e <= last; e += step) {
      const double v = std::pow(10.0, e);
      if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) ticks.push_back(v);
    }
    return ticks;
  }
  const double raw = (hi - lo) / 6;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  double step = p;
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) {
      step = m * p;
      break;
    }
  }
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) ticks.push_back(v);
  return ticks;
}

void Range(const std::vector<PlotSeries>& series, bool x, bool log, double* lo, double* hi) {
  double mn = INFINITY, mx = -INFINITY;
  for (const PlotSeries& s : series) {
    const Eigen::VectorXd& v = x ? s.x : s.y;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i]) || (log && v[i] <= 0)) continue;
      mn = std::min(mn, v[i]);
      mx = std::max(mx, v[i]);
    }
  }
  if (std::isnan(*lo)) *lo = mn;
  if (std::isnan(*hi)) *hi = mx;
}

}  // namespace

std::string XmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default:
        // Control characters other than tab and newline are not allowed in XML 1.0.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\n' && c != '\t') {
          out += ' ';
        } else {
          out += c;
        }
    }
  }
  return out;
}

std::vector<Eigen::Index> DecimationIndices(const Eigen::Ref<const Eigen::VectorXd>& y, int max_points) {
  std::vector<Eigen::Index> keep;
  const Eigen::Index n = y.size();
  const Eigen::Index buckets = std::max<Eigen::Index>(1, max_points / 2);
  if (n <= max_points) {
    for (Eigen::Index i = 0; i < n; ++i) keep.push_back(i);
    return keep;
  }
  for (Eigen::Index b = 0; b < buckets; ++b) {
    const Eigen::Index begin = b * n / buckets, end = (b + 1) * n / buckets;
    if (end <= begin) continue;
    Eigen::Index imin = begin, imax = begin;
    for (Eigen::Index i = begin; i < end; ++i) {
      if (y[i] < y[imin]) imin = i;
      if (y[i] > y[imax]) imax = i;
    }
    keep.push_back(std::min(imin, imax));
    if (imin != imax) keep.push_back(std::max(imin, imax));
  }
  return keep;
}

std::string RenderSvgPlot(const PlotOptions& o, const std::vector<PlotSeries>& series) {
  double x_lo = o.x_min, x_hi = o.x_max, y_lo = o.y_min, y_hi = o.y_max;
  Range(series, true, o.log_x, &x_lo, &x_hi);
  std::vector<PlotSeries> with_lines = series;
  for (const PlotLine& l : o.lines) {
    with_lines.push_back({"", Eigen::VectorXd(), Eigen::VectorXd::Constant(1, l.value)});
  }
  Range(with_lines, false, o.log_y, &y_lo, &y_hi);
  if (!std::isfinite(x_lo) || !std::isfinite(x_hi)) x_lo = 0, x_hi = 1;
  if (!std::isfinite(y_lo) || !std::isfinite(y_hi)) y_lo = o.log_y ? 1 : 0, y_hi = o.log_y ? 10 : 1;
  if (o.log_y) {
    y_lo = std::pow(10.0, std::floor(std::log10(y_lo)));
    y_hi = std::pow(10.0, std::ceil(std::log10(y_hi)));
    if (y_hi <= y_lo) y_hi = 10 * y_lo;
  } else {
    const double pad = y_hi > y_lo ? 0.05 * (y_hi - y_lo) : std::max(1e-12, std::abs(y_lo) * 0.1 + 1e-12);
    if (std::isnan(o.y_min)) y_lo -= pad;
    if (std::isnan(o.y_max)) y_hi += pad;
  }
  if (o.log_x) {
    if (!(x_lo > 0)) x_lo = x_hi / 1000;
  }
  if (!(x_hi > x_lo)) x_hi = x_lo + (o.log_x ? x_lo * 9 : 1);
  const double w = o.width, h = o.height;
  Axis ax{x_lo, x_hi, o.log_x, kLeft, 0};
  ax.b = (w - kLeft - kRight) / (ax.T(x_hi) - ax.T(x_lo));
  Axis ay{y_lo, y_hi, o.log_y, h - kBottom, 0};
  ay.b = -(h - kTop - kBottom) / (ay.T(y_hi) - ay.T(y_lo));

  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << o.width << "\" height=\"" << o.height
    << "\" viewBox=\"0 0 " << o.width << " " << o.height << "\" font-family=\"sans-serif\" font-size=\"11\">";
  // Frame, grid and ticks.
  s << "<rect x=\"" << kLeft << "\" y=\"" << kTop << "\" width=\"" << Num(w - kLeft - kRight)
    << "\" height=\"" << Num(h - kTop - kBottom) << "\" fill=\"none\" stroke=\"#444\"/>";
  for (const double t : Ticks(x_lo, x_hi, o.log_x)) {
    const std::string px = Num(ax.Px(t));
    s << "<line x1=\"" << px << "\" y1=\"" << kTop << "\" x2=\"" << px << "\" y2=\"" << Num(h - kBottom)
      << "\" stroke=\"#ddd\"/><text x=\"" << px << "\" y=\"" << Num(h - kBottom + 14)
      << "\" text-anchor=\"middle\">" << Tick(t) << "</text>";
  }
  for (const double t : Ticks(y_lo, y_hi, o.log_y)) {
    const std::string py = Num(ay.Px(t));
    s << "<line x1=\"" << kLeft << "\" y1=\"" << py << "\" x2=\"" << Num(w - kRight) << "\" y2=\"" << py
      << "\" stroke=\"#ddd\"/><text x=\"" << kLeft - 4 << "\" y=\"" << py
      << "\" text-anchor=\"end\" dominant-baseline=\"middle\">" << Tick(t) << "</text>";
  }
  s << "<text x=\"" << Num(kLeft + (w - kLeft - kRight) / 2) << "\" y=\"" << Num(h - 6)
    << "\" text-anchor=\"middle\">" << XmlEscape(o.x_label) << "</text>";
  s << "<text transform=\"translate(14," << Num(kTop + (h - kTop - kBottom) / 2)
    << ") rotate(-90)\" text-anchor=\"middle\">" << XmlEscape(o.y_label) << "</text>";
  // The data, clipped to the frame.
  static int clip_id = 0;
  const std::string clip = "clip" + std::to_string(++clip_id);
  s << "<clipPath id=\"" << clip << "\"><rect x=\"" << kLeft << "\" y=\"" << kTop << "\" width=\""
    << Num(w - kLeft - kRight) << "\" height=\"" << Num(h - kTop - kBottom) << "\"/></clipPath>";
  s << "<g clip-path=\"url(#" << clip << ")\">";
  for (const PlotLine& l : o.lines) {
    if (o.log_y && l.value <= 0) continue;
    const std::string py = Num(ay.Px(l.value));
    s << "<line x1=\"" << kLeft << "\" y1=\"" << py << "\" x2=\"" << Num(w - kRight) << "\" y2=\"" << py
      << "\" stroke=\"" << l.color << "\" stroke-dasharray=\"6 3\"/>";
  }
  for (const PlotSeries& p : series) {
    const auto keep = DecimationIndices(p.y, o.max_points);
    std::string points;
    for (const Eigen::Index i : keep) {
      const double x = p.x[i], y = p.y[i];
      if (!std::isfinite(x) || !std::isfinite(y) || (o.log_x && x <= 0) || (o.log_y && y <= 0)) continue;
      if (p.markers) {
        s << "<circle cx=\"" << Num(ax.Px(x)) << "\" cy=\"" << Num(ay.Px(y)) << "\" r=\"3.5\" fill=\""
          << p.color << "\"/>";
      } else {
        points += Num(ax.Px(x)) + "," + Num(ay.Px(y)) + " ";
      }
    }
    if (!points.empty()) {
      points.pop_back();
      s << "<polyline fill=\"none\" stroke=\"" << p.color << "\" stroke-width=\"1.2\""
        << (p.dashed ? " stroke-dasharray=\"5 3\"" : "") << " points=\"" << points << "\"/>";
    }
  }
  s << "</g>";
  // Legend: series then lines, top right.
  double ly = kTop + 14;
  auto legend = [&](const std::string& name, const std::string& color, bool dashed, bool marker) {
    if (name.empty()) return;
    const double lx = w - kRight - 190;
    s << "<rect x=\"" << Num(lx - 4) << "\" y=\"" << Num(ly - 10) << "\" width=\"190\" height=\"15\" fill=\"#fff\" fill-opacity=\"0.8\"/>";
    if (marker) {
      s << "<circle cx=\"" << Num(lx + 10) << "\" cy=\"" << Num(ly - 3) << "\" r=\"3.5\" fill=\"" << color << "\"/>";
    } else {
      s << "<line x1=\"" << Num(lx) << "\" y1=\"" << Num(ly - 3) << "\" x2=\"" << Num(lx + 20) << "\" y2=\""
        << Num(ly - 3) << "\" stroke=\"" << color << "\" stroke-width=\"2\""
        << (dashed ? " stroke-dasharray=\"6 3\"" : "") << "/>";
    }
    s << "<text x=\"" << Num(lx + 26) << "\" y=\"" << Num(ly) << "\">" << XmlEscape(name) << "</text>";
    ly += 15;
  };
  for (const PlotSeries& p : series) legend(p.name, p.color, p.dashed, p.markers);
  for (const PlotLine& l : o.lines) legend(l.label, l.color, true, false);
  s << "</svg>";
  return s.str();
}

}  // namespace rigloop::services::report
