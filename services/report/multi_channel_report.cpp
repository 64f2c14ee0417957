#include "services/report/multi_channel_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "core/drive_check.hpp"
#include "correction/error_metrics.hpp"
#include "correction/fatigue.hpp"
#include "correction/frf_matrix.hpp"
#include "correction/multi_channel_session.hpp"
#include "correction/psd.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/file_bytes.hpp"
#include "services/io/json_reader.hpp"
#include "services/io/time_history.hpp"
#include "services/report/svg_plot.hpp"
#include "services/report/xhtml.hpp"

namespace rigloop::services::report {
namespace fs = std::filesystem;
namespace {

// One colour per channel, repeated past ten.
const char* Colour(std::size_t i) {
  static const char* kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b",
                                   "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#d62728"};
  return kColours[i % 10];
}
constexpr const char* kRed = "#d62728";

std::string Joined(const io::JsonValue* list) {
  std::string text;
  if (list == nullptr) return text;
  for (const io::JsonValue& item : list->items()) text += (text.empty() ? "" : ", ") + item.Text();
  return text;
}

// What the directory holds; what it lacks is noted, never thrown.
struct Data {
  std::string dir;
  std::vector<std::string> notes;
  std::optional<io::JsonValue> summary;
  std::vector<rig_sim::DriveChannel> drives;  // from rig.yaml
  std::vector<rig_sim::ResponseChannel> responses;
  double fs = 0.0;
  std::optional<io::TimeHistory> final_drive;
  // The controlled channels' reference and the kept (best) iteration's response, the same
  // columns in the same order; the evaluation window the session scored them on.
  std::optional<io::TimeHistory> reference, best_response;
  int best_index = -1;
  correction::EvaluationWindow window;
  // campaign.yaml as the campaign read it: its Welch segments, band and coherence threshold.
  std::optional<MultiChannelCampaignConfig> config;
  correction::WelchOptions welch;
  // identification.csv: the identification run's drives and controlled responses.
  std::optional<io::TimeHistory> identification;
  std::string outcome = "unknown", message;

  void Try(const std::string& what, const std::function<void()>& f) {
    try {
      f();
    } catch (const std::exception& e) {
      notes.push_back(what + ": " + e.what());
    }
  }
  std::string Path(const std::string& name) const { return dir + "/" + name; }
  bool Has(const std::string& name) const { return fs::exists(Path(name)); }
};

// reference.csv, the best iteration's response and the window, as the session had them: the
// window from campaign.yaml's options through the session's own reference check.
void LoadTracking(Data& d) {
  if (!d.summary || !(d.fs > 0)) return;
  const io::JsonValue* best = d.summary->Find("best_iteration");
  if (best == nullptr || best->type() != io::JsonValue::Type::kNumber || best->Number() < 0) return;
  d.best_index = static_cast<int>(best->Number());
  char stem[32];
  std::snprintf(stem, sizeof stem, "iterations/%03d_response.csv", d.best_index);
  d.Try("reference.csv", [&] {
    d.reference = io::ReadTimeHistory(d.Path("reference.csv"), io::TimeHistoryFormat::kCsv);
  });
  d.Try(stem, [&] {
    d.best_response = io::ReadTimeHistory(d.Path(stem), io::TimeHistoryFormat::kCsv);
  });
  if (!d.reference || !d.best_response) return;
  if (d.reference->names != d.best_response->names ||
      d.reference->values.rows() != d.best_response->values.rows()) {
    d.notes.push_back(std::string(stem) + ": not the reference's channels and length");
    d.reference.reset();
    return;
  }
  d.window = {0, d.reference->values.rows()};
  if (!d.config) return;
  d.Try("the evaluation window", [&] {
    std::vector<correction::DriveChannelLimits> limits;
    for (const auto& drive : d.drives) limits.push_back({drive.name, drive.limits});
    d.window = correction::RequireUsableMultiChannelReference(
        d.reference->values, d.fs, limits, d.reference->names, d.config->settings.correction);
  });
}

// How a channel's quantity is drawn: displacement in mm, force in kN, acceleration in m/s^2.
struct Display {
  double factor = 1.0;
  std::string unit;
  std::string quantity;
};
Display DisplayOf(const Data& d, const std::string& channel) {
  rig_sim::ChannelQuantity q = rig_sim::ChannelQuantity::kDisplacement;
  for (const auto& r : d.responses) {
    if (r.name == channel) q = r.quantity;
  }
  switch (q) {
    case rig_sim::ChannelQuantity::kForce: return {1e-3, "kN", "force"};
    case rig_sim::ChannelQuantity::kAcceleration: return {1.0, "m/s^2", "acceleration"};
    case rig_sim::ChannelQuantity::kDisplacement: break;
  }
  return {1e3, "mm", "displacement"};
}

bool HaveTracking(const Data& d) { return d.reference && d.best_response && d.window.size() > 0; }

Data Load(const std::string& dir) {
  Data d;
  d.dir = dir;
  if (d.Has("summary.json")) {
    d.Try("summary.json", [&] {
      d.summary = io::ParseJson(io::ReadTextFile(d.Path("summary.json"), "the summary"));
      d.outcome = d.summary->TextAt("status");
      d.message = d.summary->TextAt("message");
    });
  } else {
    d.notes.push_back("no summary.json: the campaign did not write a result (interrupted, or "
                      "still running)");
  }
  if (d.Has("rig.yaml")) {
    d.Try("rig.yaml", [&] {
      const rig_sim::RoadSimulatorRig rig(LoadRoadRigConfig(d.Path("rig.yaml")));
      d.drives = rig.drive_channels();
      d.responses = rig.response_channels();
      d.fs = rig.sample_rate_hz();
    });
  } else {
    d.notes.push_back("no rig.yaml: the drive limits are not known");
  }
  if (d.Has("drive_final.csv")) {
    d.Try("drive_final.csv", [&] {
      d.final_drive = io::ReadTimeHistory(d.Path("drive_final.csv"), io::TimeHistoryFormat::kCsv);
    });
  }
  d.Try("campaign.yaml", [&] {
    d.config = ParseMultiChannelCampaignConfig(
        io::ReadTextFile(d.Path("campaign.yaml"), "the campaign settings"), "campaign.yaml");
    d.welch = d.config->settings.welch;
  });
  if (d.Has("identification.csv")) {
    d.Try("identification.csv", [&] {
      d.identification =
          io::ReadTimeHistory(d.Path("identification.csv"), io::TimeHistoryFormat::kCsv);
    });
  }
  LoadTracking(d);
  return d;
}

std::string SummaryFigure(const Data& d) {
  if (!d.summary) return Figure("fig-summary", "Summary", Missing("summary.json"), "");
  const io::JsonValue& s = *d.summary;
  std::string body = "<table class=\"summary\">";
  body += Row("rig", s.TextAt("rig_id") + ", " + Fmt("%g", s.NumberAt("sample_rate_hz")) + " Hz",
              "sample_rate_hz", s.NumberAt("sample_rate_hz"));
  body += Row("drive channels", Joined(s.Find("drives")));
  body += Row("controlled channels", Joined(s.Find("controlled")));
  body += Row("method, coupling", s.TextAt("method") + ", " + s.TextAt("coupling"));
  body += Row("model", s.TextAt("model"));
  if (const io::JsonValue* check = s.Find("convergence_check")) {
    body += Row("convergence check", check->TextAt("message"), "convergence_check.max_factor",
                check->NumberAt("max_factor"));
  }
  const auto number = [&](const std::string& label, const std::string& key, const char* format,
                          const std::string& unit) {
    const io::JsonValue* v = s.Find(key);
    if (v == nullptr || v->type() != io::JsonValue::Type::kNumber) return Row(label, "-", key);
    return Row(label, Fmt(format, v->Number()) + unit, key, v->Number());
  };
  body += number("tolerance", "tolerance_percent", "%g", " %");
  body += number("replays (with the identification run)", "replays", "%.0f", "");
  body += number("best iteration", "best_iteration", "%.0f", "");
  body += number("rollbacks", "rollbacks", "%.0f", "");
  body += number("final worst e_rel", "final_worst_percent", "%.4g", " %");
  if (const io::JsonValue* wall = s.Find("wall_time_s")) {
    body += Row("wall time", Fmt("%.1f", wall->NumberAt("total")) + " s", "wall_time_s.total",
                wall->NumberAt("total"));
  }
  body += "</table><table class=\"channels\"><tr><th>controlled channel</th><th>final e_rel</th>"
          "<th>noise floor</th></tr>";
  const io::JsonValue* finals = s.Find("final_percent");
  const io::JsonValue* floors = s.Find("noise_floor_percent");
  if (finals != nullptr) {
    for (const auto& [name, value] : finals->members()) {
      const io::JsonValue* floor = floors != nullptr ? floors->Find(name) : nullptr;
      body += "<tr><th>" + XmlEscape(name) + "</th><td data-key=\"final_percent." +
              XmlEscape(name) + "\" data-value=\"" + Exact(value.Number()) + "\">" +
              Fmt("%.4g", value.Number()) + " %</td><td>" +
              (floor != nullptr ? Fmt("%.4g", floor->Number()) + " %" : std::string("-")) +
              "</td></tr>";
    }
  }
  body += "</table>";
  if (const io::JsonValue* candidates = s.Find("candidates")) {
    body += "<table class=\"candidates\"><tr><th>candidate model: convergence check</th></tr>";
    for (const io::JsonValue& c : candidates->items()) {
      body += "<tr><td>" + XmlEscape(c.Text()) + "</td></tr>";
    }
    body += "</table>";
  }
  return Figure("fig-summary", "Summary", body,
                "The campaign as summary.json states it; e_rel is the rms of r - y over the "
                "evaluation window relative to the reference's, per controlled channel.");
}

std::string ConvergenceFigure(const Data& d) {
  const io::JsonValue* iterations = d.summary ? d.summary->Find("iterations") : nullptr;
  if (iterations == nullptr || iterations->items().empty()) {
    return Figure("fig-convergence", "Convergence per channel", Missing("iterations"), "");
  }
  const std::vector<std::string> names = [&] {
    std::vector<std::string> out;
    if (const io::JsonValue* c = d.summary->Find("controlled")) {
      for (const io::JsonValue& item : c->items()) out.push_back(item.Text());
    }
    return out;
  }();
  const auto n = static_cast<Eigen::Index>(iterations->items().size());
  std::vector<PlotSeries> series;
  std::vector<double> back_x, back_y;
  for (std::size_t c = 0; c < names.size(); ++c) {
    PlotSeries line;
    line.name = names[c];
    line.color = Colour(c);
    line.x.resize(n);
    line.y.resize(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const io::JsonValue& it = iterations->items()[static_cast<std::size_t>(i)];
      line.x(i) = it.NumberAt("index");
      const io::JsonValue* e = it.Find("rel_rms_error_percent");
      line.y(i) = e != nullptr ? e->NumberAt(names[c], std::numeric_limits<double>::quiet_NaN())
                               : std::numeric_limits<double>::quiet_NaN();
      if (c == 0 && it.Find("rolled_back") != nullptr && it.Find("rolled_back")->Bool()) {
        back_x.push_back(it.NumberAt("index"));
        back_y.push_back(it.NumberAt("worst_percent"));
      }
    }
    series.push_back(line);
  }
  if (!back_x.empty()) {
    PlotSeries back;
    back.name = "rolled back (worst channel)";
    back.color = kRed;
    back.markers = true;
    back.x = Eigen::Map<const Eigen::VectorXd>(back_x.data(), static_cast<Eigen::Index>(back_x.size()));
    back.y = Eigen::Map<const Eigen::VectorXd>(back_y.data(), static_cast<Eigen::Index>(back_y.size()));
    series.push_back(back);
  }
  PlotOptions o;
  o.x_label = "iteration";
  o.y_label = "e_rel (%)";
  o.log_y = true;
  const double tolerance = d.summary->NumberAt("tolerance_percent");
  if (tolerance > 0) o.lines = {{tolerance, "tolerance", kRed}};
  return Figure("fig-convergence", "Convergence per channel", RenderSvgPlot(o, series),
                "e_rel of every controlled channel by iteration (log scale); the session decides "
                "on the worst one; red points are iterations it rolled back.");
}

std::string LimitsFigure(const Data& d) {
  if (!d.final_drive || d.drives.empty() || !(d.fs > 0)) {
    return Figure("fig-limits", "Kept drive and each actuator's limits",
                  Missing("drive_final.csv or rig.yaml"), "No drive to check.");
  }
  const io::TimeHistory& h = *d.final_drive;
  std::string body = "<table class=\"limits\"><tr><th>drive channel</th><th>quantity</th>"
                     "<th>peak</th><th>limit</th><th>margin left</th></tr>";
  const auto margin = [](double peak, double limit) {
    return limit > 0 ? Fmt("%.1f", 100.0 * (1.0 - peak / limit)) + " %"
                     : std::string("not checked");
  };
  std::vector<PlotSeries> series;
  const Eigen::Index n = h.values.rows();
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(n, 0.0, static_cast<double>(n - 1)) / d.fs;
  double smallest_stroke = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < h.names.size(); ++c) {
    const rig_sim::DriveChannel* channel = nullptr;
    for (const auto& drive : d.drives) {
      if (drive.name == h.names[c]) channel = &drive;
    }
    if (channel == nullptr) {
      body += "<tr><th>" + XmlEscape(h.names[c]) + "</th><td colspan=\"4\" class=\"missing\">not "
              "a drive channel of the rig</td></tr>";
      continue;
    }
    const core::RigLimits& lim = channel->limits;
    smallest_stroke = std::min(smallest_stroke, lim.stroke_m);
    const Eigen::VectorXd x = h.values.col(static_cast<Eigen::Index>(c));
    const core::DrivePeaks peaks = core::DrivePeaksOf(x, d.fs, core::DriveCheckOptions{});
    const std::string key = "limits." + channel->name;
    const auto row = [&](const std::string& quantity, const std::string& what, double peak,
                         const std::string& shown, const std::string& limit_text, double limit) {
      return "<tr><th>" + XmlEscape(channel->name) + "</th><td>" + quantity + "</td><td data-key=\"" +
             XmlEscape(key + "." + what) + "\" data-value=\"" + Exact(peak) + "\">" + shown +
             "</td><td>" + limit_text + "</td><td>" + margin(peak, limit) + "</td></tr>";
    };
    body += row("stroke", "stroke_m", peaks.stroke_m, Fmt("%.3f", peaks.stroke_m * 1e3) + " mm",
                Fmt("%.1f", lim.stroke_m * 1e3) + " mm", lim.stroke_m);
    body += row("velocity", "velocity_m_s", peaks.velocity_m_s,
                Fmt("%.3f", peaks.velocity_m_s) + " m/s", Fmt("%.2f", lim.velocity_m_s) + " m/s",
                lim.velocity_m_s);
    body += row("acceleration", "acceleration_m_s2", peaks.acceleration_m_s2,
                Fmt("%.2f", peaks.acceleration_m_s2) + " m/s^2",
                lim.acceleration_m_s2 > 0 ? Fmt("%.1f", lim.acceleration_m_s2) + " m/s^2"
                                          : std::string("not set"),
                lim.acceleration_m_s2);
    PlotSeries line;
    line.name = channel->name;
    line.color = Colour(c);
    line.x = t;
    line.y = x * 1e3;
    series.push_back(line);
  }
  body += "</table>";
  PlotOptions o;
  o.x_label = "time (s)";
  o.y_label = "drive (mm)";
  if (std::isfinite(smallest_stroke)) {
    o.lines = {{smallest_stroke * 1e3, "+stroke (smallest)", kRed},
               {-smallest_stroke * 1e3, "-stroke (smallest)", kRed}};
  }
  body = RenderSvgPlot(o, series) + body;
  return Figure("fig-limits", "Kept drive and each actuator's limits", body,
                "The drive the rig will play, per actuator, from rest and back, against that "
                "actuator's stroke, velocity and acceleration limits (the drive check's "
                "differences): the margin is what is left.");
}

std::string TrackingFigure(const Data& d) {
  if (!HaveTracking(d)) {
    return Figure("fig-tracking", "Reference and kept response per channel",
                  Missing("reference.csv or the kept iteration's response"), "Nothing to compare.");
  }
  const io::TimeHistory& r = *d.reference;
  const Eigen::Index n = r.values.rows();
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(n, 0.0, static_cast<double>(n - 1)) / d.fs;
  std::string body;
  for (std::size_t c = 0; c < r.names.size(); ++c) {
    const auto col = static_cast<Eigen::Index>(c);
    const Display show = DisplayOf(d, r.names[c]);
    const Eigen::VectorXd ref = r.values.col(col), y = d.best_response->values.col(col);
    const double e = correction::ComputeMetrics(ref, y, Eigen::VectorXd::Zero(n), d.window)
                         .rel_rms_error_percent;
    PlotOptions o;
    o.x_label = "time (s)";
    o.y_label = r.names[c] + " (" + show.unit + ")";
    o.height = 220;
    body += "<h3>" + XmlEscape(r.names[c]) + ": e_rel <span data-key=\"tracking." +
            XmlEscape(r.names[c]) + ".percent\" data-value=\"" + Exact(e) + "\">" +
            Fmt("%.4g", e) + " %</span></h3>";
    body += RenderSvgPlot(o, {{"reference", t, ref * show.factor, Colour(0)},
                              {"iteration " + std::to_string(d.best_index), t, y * show.factor,
                               Colour(1), false, true},
                              {"error r - y", t, (ref - y) * show.factor, kRed}});
  }
  return Figure("fig-tracking", "Reference and kept response per channel", body,
                "Every controlled channel: the reference, the response of the iteration the "
                "campaign kept, and their difference; e_rel over the evaluation window, as "
                "summary.json scores it.");
}

std::string PsdFigure(const Data& d) {
  if (!HaveTracking(d) || d.window.size() < d.welch.segment_length) {
    return Figure("fig-psd", "Power spectral density per channel",
                  Missing("a kept response of at least one Welch segment"), "No spectrum.");
  }
  const io::TimeHistory& r = *d.reference;
  std::string body;
  for (std::size_t c = 0; c < r.names.size(); ++c) {
    const auto col = static_cast<Eigen::Index>(c);
    const Display show = DisplayOf(d, r.names[c]);
    const Eigen::VectorXd ref = r.values.col(col).segment(d.window.begin, d.window.size()) * show.factor;
    const Eigen::VectorXd y =
        d.best_response->values.col(col).segment(d.window.begin, d.window.size()) * show.factor;
    const auto pr = correction::EstimatePsdWelch(ref, d.fs, d.welch);
    const auto py = correction::EstimatePsdWelch(y, d.fs, d.welch);
    const auto pe = correction::EstimatePsdWelch(ref - y, d.fs, d.welch);
    const Eigen::Index bins = pr.frequency_hz.size() - 1;
    PlotOptions o;
    o.x_label = "frequency (Hz)";
    o.y_label = r.names[c] + " PSD (" + show.unit + "^2/Hz)";
    o.log_x = true;
    o.log_y = true;
    o.height = 240;
    const Eigen::VectorXd f = pr.frequency_hz.tail(bins);
    body += RenderSvgPlot(o, {{"reference", f, pr.density.tail(bins), Colour(0)},
                              {"kept response", f, py.density.tail(bins), Colour(1), false, true},
                              {"error", f, pe.density.tail(bins), kRed}});
  }
  return Figure("fig-psd", "Power spectral density per channel (Welch)", body,
                "Where each channel's energy is and where its error is left: the error's "
                "spectrum should lie well below the reference's where the reference has energy.");
}

std::string FatigueFigure(const Data& d) {
  if (!HaveTracking(d)) {
    return Figure("fig-fatigue", "Fatigue equivalence per channel",
                  Missing("reference.csv or the kept iteration's response"), "Nothing to compare.");
  }
  const io::TimeHistory& r = *d.reference;
  std::string body = "<table class=\"fatigue\"><tr><th>channel</th>";
  for (double m : correction::FatigueComparison::kSlopes) {
    body += "<th>damage ratio, m = " + Fmt("%.0f", m) + "</th>";
  }
  body += "<th>cycles (reference / response)</th><th>largest range (reference / response)</th></tr>";
  for (std::size_t c = 0; c < r.names.size(); ++c) {
    const auto col = static_cast<Eigen::Index>(c);
    const Display show = DisplayOf(d, r.names[c]);
    const correction::FatigueComparison f = correction::CompareFatigue(
        d.best_response->values.col(col).segment(d.window.begin, d.window.size()),
        r.values.col(col).segment(d.window.begin, d.window.size()));
    body += "<tr><th>" + XmlEscape(r.names[c]) + "</th>";
    for (int k = 0; k < 3; ++k) {
      body += "<td data-key=\"fatigue." + XmlEscape(r.names[c]) + ".damage_ratio." +
              std::to_string(k) + "\" data-value=\"" + Exact(f.damage_ratio[k]) + "\">" +
              Fmt("%.4f", f.damage_ratio[k]) + "</td>";
    }
    body += "<td>" + Fmt("%.1f", f.reference_cycles) + " / " + Fmt("%.1f", f.response_cycles) +
            "</td><td>" + Fmt("%.4g", f.reference_max_range * show.factor) + " / " +
            Fmt("%.4g", f.response_max_range * show.factor) + " " + show.unit + "</td></tr>";
  }
  body += "</table>";
  return Figure("fig-fatigue", "Fatigue equivalence per channel", body,
                "Does each channel's response do the reference's damage over the evaluation "
                "window? Pseudo-damage ratios response / reference (rainflow per ASTM E1049-85, "
                "Miner's sum of S^m) near 1 for m = 3, 5 and 10 say yes; m = 10 weighs the "
                "largest cycles most.");
}


// The identification run's H1 matrix as the campaign estimated it (identification.csv, the
// Welch segments of campaign.yaml): per controlled channel |H| from every drive, and every
// channel's multiple coherence with the threshold the campaign trusts bins above.
std::string FrfFigure(const Data& d) {
  const char* title = "The rig's frequency-response matrix (identification run, H1)";
  if (!d.identification || !d.config || !(d.fs > 0)) {
    return Figure("fig-frf", title, Missing("identification.csv, campaign.yaml or rig.yaml"),
                  "No frequency response.");
  }
  const io::TimeHistory& id = *d.identification;
  // Its columns: the corrected drives (campaign.yaml's, else every drive of the rig), then the
  // controlled responses.
  const auto nd = static_cast<Eigen::Index>(d.config->drives.empty() ? d.drives.size()
                                                                      : d.config->drives.size());
  const Eigen::Index nr = static_cast<Eigen::Index>(id.names.size()) - nd;
  if (nd == 0 || nr <= 0) {
    return Figure("fig-frf", title,
                  Missing("the drive and response columns of identification.csv"),
                  "No frequency response.");
  }
  std::vector<std::string> drive_names(id.names.begin(), id.names.begin() + nd);
  std::vector<std::string> response_names(id.names.begin() + nd, id.names.end());
  const MultiChannelCampaignSettings& settings = d.config->settings;
  const correction::FrfMatrixEstimate h1 = correction::EstimateFrfMatrixH1(
      id.values.leftCols(nd), id.values.rightCols(nr), d.fs, drive_names, response_names,
      settings.welch);
  // The bins drawn and scored: excited, above 0 Hz, up to the excitation's band edge.
  std::vector<Eigen::Index> bins;
  for (Eigen::Index k = 1; k < h1.frequency_hz.size(); ++k) {
    if (h1.excited(k) > 0.0 && h1.frequency_hz(k) <= settings.excitation.band_high_hz) {
      bins.push_back(k);
    }
  }
  if (bins.empty()) {
    return Figure("fig-frf", title, Missing("an excited bin below the excitation's band edge"),
                  "No frequency response.");
  }
  const auto count = static_cast<Eigen::Index>(bins.size());
  const auto bin = [&bins](Eigen::Index i) { return bins[static_cast<std::size_t>(i)]; };
  Eigen::VectorXd f(count);
  for (Eigen::Index i = 0; i < count; ++i) f(i) = h1.frequency_hz(bin(i));
  const double threshold = settings.coherence_threshold;
  std::string body = "<table class=\"frf\"><tr><th>channel</th><th>bins with multiple coherence "
                     ">= " + Fmt("%.2f", threshold) + "</th><th>mean multiple coherence</th></tr>";
  std::vector<PlotSeries> coherence;
  std::string plots;
  for (Eigen::Index r = 0; r < nr; ++r) {
    const std::string& channel = response_names[static_cast<std::size_t>(r)];
    const Display show = DisplayOf(d, channel);
    Eigen::VectorXd gamma(count);
    std::vector<PlotSeries> series;
    for (Eigen::Index j = 0; j < nd; ++j) {
      Eigen::VectorXd magnitude(count);
      for (Eigen::Index i = 0; i < count; ++i) {
        // Per mm of drive: the drives are displacements in metres.
        const Eigen::MatrixXcd& g = h1.response[static_cast<std::size_t>(bin(i))];
        magnitude(i) = std::abs(g(r, j)) * show.factor / 1e3;
      }
      series.push_back({"from " + drive_names[static_cast<std::size_t>(j)], f, magnitude,
                        Colour(static_cast<std::size_t>(j))});
    }
    Eigen::Index coherent = 0;
    for (Eigen::Index i = 0; i < count; ++i) {
      gamma(i) = h1.multiple_coherence(bin(i), r);
      if (gamma(i) >= threshold) ++coherent;
    }
    const double fraction = static_cast<double>(coherent) / static_cast<double>(count);
    body += "<tr><th>" + XmlEscape(channel) + "</th><td data-key=\"frf." + XmlEscape(channel) +
            ".coherent_fraction\" data-value=\"" + Exact(fraction) + "\">" +
            Fmt("%.1f", 100.0 * fraction) + " %</td><td>" + Fmt("%.3f", gamma.mean()) +
            "</td></tr>";
    coherence.push_back({channel, f, gamma, Colour(static_cast<std::size_t>(r))});
    PlotOptions o;
    o.x_label = "frequency (Hz)";
    o.y_label = "|H| " + channel + " (" + show.unit + "/mm)";
    o.log_x = true;
    o.log_y = true;
    o.height = 220;
    plots += "<h3>" + XmlEscape(channel) + "</h3>" + RenderSvgPlot(o, series);
  }
  body += "</table>";
  PlotOptions o;
  o.x_label = "frequency (Hz)";
  o.y_label = "multiple coherence";
  o.log_x = true;
  o.y_min = 0.0;
  o.y_max = 1.0;
  o.height = 220;
  o.lines.push_back({threshold, "trusted above " + Fmt("%.2f", threshold)});
  body += RenderSvgPlot(o, coherence) + plots;
  return Figure("fig-frf", title, body,
                "How each controlled channel answers every drive (the H1 estimate of the "
                "identification run, " + std::to_string(h1.segments) + " Welch segments of " +
                std::to_string(settings.welch.segment_length) + " samples, excited bins up to "
                "the excitation's " + Fmt("%.0f", settings.excitation.band_high_hz) +
                " Hz): curves from the other drives close to a channel's own say the rig is "
                "coupled there; where the multiple coherence is below the threshold the "
                "campaign did not trust the measurement (noise, nonlinearity, or no energy).");
}

}  // namespace

bool IsMultiChannelCampaignDir(const std::string& dir) {
  return fs::exists(dir + "/rig.yaml") && IsRoadRigConfig(dir + "/rig.yaml");
}

std::string MultiChannelReportXhtml(const std::string& dir) {
  if (!fs::is_directory(dir)) throw std::invalid_argument("report: no campaign directory " + dir);
  Data d = Load(dir);
  std::string figures;
  const auto add = [&](const std::string& what, const std::function<std::string()>& f) {
    try {
      figures += f();
    } catch (const std::exception& e) {
      d.notes.push_back(what + ": " + e.what());
    }
  };
  add("summary", [&] { return SummaryFigure(d); });
  add("convergence", [&] { return ConvergenceFigure(d); });
  add("tracking", [&] { return TrackingFigure(d); });
  add("psd", [&] { return PsdFigure(d); });
  add("fatigue", [&] { return FatigueFigure(d); });
  add("limits", [&] { return LimitsFigure(d); });
  add("frequency response", [&] { return FrfFigure(d); });
  const bool good = d.outcome == "converged" || d.outcome == "at_floor" ||
                    d.outcome == "stalled" || d.outcome == "max_iterations";
  const std::string name = XmlEscape(fs::path(dir).filename().string());
  std::string html;
  html += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!DOCTYPE html>\n";
  html += "<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\" xml:lang=\"en\"><head>"
          "<meta charset=\"UTF-8\"/>";
  html += "<title>rigloop multi-channel campaign report: " + name + "</title>";
  html += "<style>body{font-family:sans-serif;margin:1.5em;max-width:960px;color:#222}"
          "figure{margin:0 0 2em 0;border-top:1px solid #ccc}"
          "figcaption{font-style:italic;color:#444}table{border-collapse:collapse;margin:.5em 0}"
          "th,td{border:1px solid #ccc;padding:2px 8px;text-align:left}"
          ".outcome{padding:.6em;font-size:1.2em}.good{background:#e5f5e0}"
          ".bad{background:#fde0dd}.missing{color:#a00}</style></head><body>\n";
  html += "<h1>Multi-channel campaign report: " + name + "</h1>\n";
  html += "<p class=\"outcome " + std::string(good ? "good" : "bad") +
          "\" id=\"outcome\">Outcome: <b>" + XmlEscape(d.outcome) + "</b>" +
          (d.message.empty() ? "" : ": " + XmlEscape(d.message)) + "</p>\n";
  if (!d.notes.empty()) {
    html += "<ul class=\"notes\">";
    for (const std::string& n : d.notes) html += "<li>" + XmlEscape(n) + "</li>";
    html += "</ul>\n";
  }
  html += figures;
  html += "<p class=\"footer\">Directory " + XmlEscape(dir) +
          ". Plots are decimated for drawing (min/max per bucket); every figure is computed on "
          "the full records.</p></body></html>\n";
  return html;
}

std::string WriteMultiChannelReport(const std::string& dir, std::string out_file) {
  if (out_file.empty()) out_file = dir + "/report.html";
  io::WriteFileAtomically(out_file, MultiChannelReportXhtml(dir));
  return out_file;
}

}  // namespace rigloop::services::report
