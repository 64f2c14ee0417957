#include "services/report/campaign_report.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "core/drive_check.hpp"
#include "correction/correction_session.hpp"
#include "correction/error_metrics.hpp"
#include "correction/fatigue.hpp"
#include "correction/frf.hpp"
#include "correction/psd.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "services/io/atomic_file.hpp"
#include "services/io/csv.hpp"
#include "services/io/file_bytes.hpp"
#include "services/io/json_reader.hpp"
#include "services/report/svg_plot.hpp"
#include "services/report/xhtml.hpp"

namespace rigloop::services::report {
namespace fs = std::filesystem;
namespace {

constexpr const char* kBlue = "#1f77b4";
constexpr const char* kOrange = "#ff7f0e";
constexpr const char* kGreen = "#2ca02c";
constexpr const char* kRed = "#d62728";
constexpr const char* kGrey = "#7f7f7f";

std::string Nnn(int i) {
  char b[16];
  std::snprintf(b, sizeof b, "%03d", i);
  return b;
}

Eigen::VectorXd Times(Eigen::Index n, double fs, Eigen::Index begin = 0) {
  return (Eigen::VectorXd::LinSpaced(n, 0.0, static_cast<double>(n - 1)).array() +
          static_cast<double>(begin)) / fs;
}

double Rms(const Eigen::VectorXd& x) { return x.size() ? x.norm() / std::sqrt(static_cast<double>(x.size())) : 0.0; }

// Everything the report can find in the directory; what it cannot is noted, never thrown.
struct Data {
  std::string dir;
  std::vector<std::string> notes;
  std::optional<io::JsonValue> summary;
  std::optional<CampaignSettings> settings;
  std::optional<rig_sim::Msp25Config> rig;
  double fs = 0.0;
  Eigen::VectorXd reference;
  std::string reference_source;
  std::vector<correction::IterationRecord> iterations;
  int first_index = -1, final_index = -1;
  Eigen::VectorXd first_response, final_response, final_drive;
  Eigen::VectorXd id_u, id_y;
  Eigen::VectorXd model_f;
  Eigen::VectorXcd model_g;
  std::string model_spec;
  correction::EvaluationWindow window;
  std::string outcome, message;
  bool outcome_known = false;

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

Data Load(const std::string& dir, const ReportContext& context) {
  Data d;
  d.dir = dir;
  if (d.Has("summary.json")) {
    d.Try("summary.json", [&] { d.summary = io::ParseJson(io::ReadTextFile(d.Path("summary.json"), "the summary")); });
  } else {
    d.notes.push_back("no summary.json: the campaign did not write a result (it failed over a "
                      "resumable directory, was interrupted, or is still running)");
  }
  if (d.Has("campaign.yaml")) {
    d.Try("campaign.yaml", [&] { d.settings = LoadCampaignSettings(d.Path("campaign.yaml")); });
  }
  if (d.Has("rig.yaml")) {
    d.Try("rig.yaml", [&] {
      d.rig = LoadRigConfig(d.Path("rig.yaml"));
      d.fs = d.rig->rates.output_hz;
    });
  }
  std::optional<correction::SessionState> state;
  if (d.Has("session_state.txt")) {
    d.Try("session_state.txt", [&] {
      state = correction::DeserializeSessionState(io::ReadTextFile(d.Path("session_state.txt"), "the session state"));
      if (!(d.fs > 0)) d.fs = state->sample_rate_hz;
    });
  }
  if (d.Has("reference.csv")) {
    d.Try("reference.csv", [&] {
      const SignalCsv r = ReadReferenceCsv(d.Path("reference.csv"));
      d.reference = r.values;
      d.reference_source = "reference.csv";
      if (!(d.fs > 0)) d.fs = r.sample_rate_hz;
    });
  } else if (state) {
    d.reference = state->reference_m;
    d.reference_source = "session_state.txt";
  }
  // Outcome: the caller's word first, then summary.json's.
  if (context.outcome) {
    d.outcome = ToString(*context.outcome);
    d.message = context.message;
    d.outcome_known = true;
  } else if (d.summary) {
    d.outcome = d.summary->TextAt("status");
    d.message = d.summary->TextAt("message");
    d.outcome_known = !d.outcome.empty();
  }
  if (!d.outcome_known) d.outcome = "unknown";
  // Iterations: summary.json's, else the session state's.
  if (d.summary && d.summary->Find("iterations") != nullptr) {
    for (const io::JsonValue& it : d.summary->Find("iterations")->items()) {
      correction::IterationRecord r;
      r.index = static_cast<int>(it.NumberAt("index"));
      r.metrics.rel_rms_error_percent = it.NumberAt("rel_rms_error_percent");
      r.metrics.peak_error_m = it.NumberAt("peak_error");
      r.metrics.drive_peak_m = it.NumberAt("drive_peak");
      r.gain = it.NumberAt("gain");
      r.clipped = it.Find("clipped") != nullptr && it.Find("clipped")->Bool();
      r.rolled_back = it.Find("rolled_back") != nullptr && it.Find("rolled_back")->Bool();
      r.within_scatter = it.Find("within_scatter") != nullptr && it.Find("within_scatter")->Bool();
      r.repeat = it.Find("repeat") != nullptr && it.Find("repeat")->Bool();
      d.iterations.push_back(r);
    }
  } else if (state) {
    d.iterations = state->history;
  }
  double best = INFINITY;
  for (const auto& r : d.iterations) {
    if (d.first_index < 0) d.first_index = r.index;
    // The best drive: the lowest e_rel of a correction (a repeat replays a drive already kept).
    if (!r.rolled_back && !r.repeat && r.metrics.rel_rms_error_percent < best) {
      best = r.metrics.rel_rms_error_percent;
      d.final_index = r.index;
    }
  }
  auto response = [&](int index, Eigen::VectorXd* out) {
    const std::string name = "iterations/" + Nnn(index) + "_response.csv";
    if (index < 0 || !d.Has(name)) return;
    d.Try(name, [&] { *out = io::ReadCsv(d.Path(name)).Column("response"); });
  };
  response(d.first_index, &d.first_response);
  response(d.final_index, &d.final_response);
  if (d.Has("drive_final.csv")) {
    d.Try("drive_final.csv", [&] { d.final_drive = io::ReadCsv(d.Path("drive_final.csv")).Column("drive"); });
  } else if (d.final_index >= 0 && d.Has("iterations/" + Nnn(d.final_index) + "_drive.csv")) {
    const std::string name = "iterations/" + Nnn(d.final_index) + "_drive.csv";
    d.Try(name, [&] { d.final_drive = io::ReadCsv(d.Path(name)).Column("drive"); });
  }
  if (d.Has("identification.csv")) {
    d.Try("identification.csv", [&] {
      const io::CsvTable t = io::ReadCsv(d.Path("identification.csv"));
      d.id_u = t.Column("drive");
      d.id_y = t.Column("response");
    });
  }
  if (d.Has("model_response.csv")) {
    d.Try("model_response.csv", [&] {
      const io::CsvTable t = io::ReadCsv(d.Path("model_response.csv"));
      d.model_f = t.Column("f_hz");
      d.model_g = t.Column("re").cast<std::complex<double>>() +
                  std::complex<double>(0, 1) * t.Column("im").cast<std::complex<double>>();
    });
  }
  if (d.summary && d.summary->Find("model") != nullptr) d.model_spec = d.summary->Find("model")->TextAt("spec");
  if (d.model_spec.empty() && d.Has("model.json")) {
    d.Try("model.json", [&] { d.model_spec = io::ParseJson(io::ReadTextFile(d.Path("model.json"), "the model")).TextAt("spec"); });
  }
  d.window = {0, d.reference.size()};
  if (d.reference.size() > 0 && d.settings && d.rig) {
    d.Try("evaluation window", [&] {
      d.window = correction::RequireUsableReference(d.reference, d.fs, d.rig->limits, d.settings->correction);
    });
  }
  return d;
}

// ---- XHTML pieces ----

// A summary.json number as a row: shown as `format` of value * scale, exact in data-value.
// "converged: e_rel ..." under the outcome converged reads "e_rel ...": the word once.
std::string Unprefixed(const std::string& message, const std::string& outcome) {
  const std::string prefix = outcome + ": ";
  return message.rfind(prefix, 0) == 0 ? message.substr(prefix.size()) : message;
}

std::string NumberRow(const Data& d, const std::string& label, const std::string& key,
                      const char* format, double scale = 1.0, const std::string& unit = "") {
  const io::JsonValue* v = d.summary ? d.summary->Find(key) : nullptr;
  if (v == nullptr || v->type() != io::JsonValue::Type::kNumber) return Row(label, "-", key);
  return Row(label, Fmt(format, v->Number() * scale) + unit, key, v->Number());
}

std::string SummaryFigure(const Data& d) {
  std::string t = "<table class=\"summary\">";
  if (d.rig) {
    t += Row("rig", d.rig->rig_id + " (" + Fmt("%.0f", d.rig->rates.output_hz) + " Hz; stroke " +
                        Fmt("%.1f", d.rig->limits.stroke_m * 1e3) + " mm, velocity " +
                        Fmt("%.2f", d.rig->limits.velocity_m_s) + " m/s)");
  } else {
    t += Row("rig", "- (no rig.yaml)");
  }
  if (d.reference.size() > 0) {
    t += Row("reference", d.reference_source + ": " + Fmt("%.2f", static_cast<double>(d.reference.size()) / d.fs) +
                              " s at " + Fmt("%.0f", d.fs) + " Hz, peak " +
                              Fmt("%.3f", d.reference.cwiseAbs().maxCoeff() * 1e3) + " mm, rms " +
                              Fmt("%.3f", Rms(d.reference) * 1e3) + " mm");
  } else {
    t += Row("reference", "- (no reference.csv)");
  }
  t += Row("outcome", d.outcome, "status");
  if (!d.message.empty()) t += Row("message", d.message, "message");
  t += Row("method", d.summary ? d.summary->TextAt("method") : (d.settings ? ToString(d.settings->method) : "-"), "method");
  const io::JsonValue* model = d.summary ? d.summary->Find("model") : nullptr;
  if (model != nullptr) {
    t += Row("chosen model", model->TextAt("spec"), "model.spec");
    t += Row("its validation fit", Fmt("%.2f", model->NumberAt("fit")) + " %", "model.fit", model->NumberAt("fit"));
  } else {
    t += Row("chosen model", d.model_spec.empty() ? "-" : d.model_spec, "model.spec");
  }
  t += Row("iterations", std::to_string(d.iterations.size()) + " (index 0 .. " +
                             std::to_string(d.iterations.empty() ? 0 : d.iterations.back().index) + ")",
           "iterations", static_cast<double>(d.iterations.size()));
  t += NumberRow(d, "rolled back", "rollbacks", "%.0f");
  t += NumberRow(d, "replays", "replays", "%.0f");
  t += NumberRow(d, "final rel. rms error", "final_rel_rms_error_percent", "%.4f", 1.0, " %");
  t += NumberRow(d, "final peak error", "final_peak_error", "%.4f", 1e3, " mm");
  const io::JsonValue* floor = d.summary ? d.summary->Find("noise_floor_percent") : nullptr;
  if (floor != nullptr && floor->type() == io::JsonValue::Type::kNumber && floor->Number() == 0) {
    // 0 means "not known": the rig does not know its transducer noise (a controller bridge) and
    // the campaign setting measurement_noise_rms_m was left at 0.
    t += Row("noise floor",
             "not known (the rig does not know its transducer noise; measurement_noise_rms_m is "
             "not set)",
             "noise_floor_percent", 0.0);
  } else if (floor != nullptr && floor->type() == io::JsonValue::Type::kNumber) {
    const std::string source = d.summary->TextAt("noise_floor_source");
    t += Row("noise floor",
             Fmt("%.4f", floor->Number()) + " %" + (source.empty() ? "" : " (" + source + ")"),
             "noise_floor_percent", floor->Number());
  } else {
    t += Row("noise floor", "-", "noise_floor_percent");
  }
  if (d.summary && d.summary->NumberAt("noise_floor_percent") > 0) {
    // summary.json's own ratio; a summary from before it was written: computed here.
    const io::JsonValue* stored = d.summary->Find("noise_floor_ratio");
    const double ratio = stored != nullptr && stored->type() == io::JsonValue::Type::kNumber
                             ? stored->Number()
                             : d.summary->NumberAt("final_rel_rms_error_percent") /
                                   d.summary->NumberAt("noise_floor_percent");
    t += Row("error / noise floor", Fmt("%.2f", ratio), "noise_floor_ratio", ratio);
  }
  t += NumberRow(d, "wall time", "wall_s", "%.2f", 1.0, " s");
  t += "</table>";
  const io::JsonValue* candidates = d.summary ? d.summary->Find("candidates") : nullptr;
  if (candidates != nullptr && !candidates->items().empty()) {
    t += "<table class=\"candidates\"><tr><th>candidate</th><th>status</th><th>validation fit (%)</th>"
         "<th>estimation fit (%)</th><th>chosen</th></tr>";
    for (const io::JsonValue& c : candidates->items()) {
      const bool chosen = c.Find("chosen") != nullptr && c.Find("chosen")->Bool();
      t += "<tr><td>" + XmlEscape(c.TextAt("spec")) + "</td><td>" + XmlEscape(c.TextAt("status")) +
           "</td><td>" + Fmt("%.2f", c.NumberAt("fit_validation")) + "</td><td>" +
           Fmt("%.2f", c.NumberAt("fit_estimation")) + "</td><td>" + (chosen ? "yes" : "") + "</td></tr>";
    }
    t += "</table>";
  }
  return Figure("fig-summary", "Summary", t,
                "What ran and how it ended: the final error is of the best iteration, over the "
                "evaluation window; compare it with the noise floor.");
}

std::string ConvergenceFigure(const Data& d) {
  if (d.iterations.empty()) return Figure("fig-convergence", "Convergence", Missing("no iteration was played"), "No iteration to show.");
  const auto n = static_cast<Eigen::Index>(d.iterations.size());
  Eigen::VectorXd k(n), e(n), p(n);
  std::vector<Eigen::Index> rolled;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& r = d.iterations[static_cast<std::size_t>(i)];
    k[i] = r.index;
    e[i] = r.metrics.rel_rms_error_percent;
    p[i] = r.metrics.peak_error_m * 1e3;
    if (r.rolled_back) rolled.push_back(i);
  }
  Eigen::VectorXd rk(rolled.size()), re(rolled.size()), rp(rolled.size());
  for (std::size_t j = 0; j < rolled.size(); ++j) {
    rk[j] = k[rolled[j]];
    re[j] = e[rolled[j]];
    rp[j] = p[rolled[j]];
  }
  PlotOptions o;
  o.x_label = "iteration";
  o.y_label = "rel. rms error (%)";
  o.log_y = true;
  o.height = 240;
  o.x_min = k.minCoeff() - 0.5;
  o.x_max = k.maxCoeff() + 0.5;
  if (d.settings && d.settings->correction.tolerance_percent > 0) {
    o.lines.push_back({d.settings->correction.tolerance_percent, "tolerance", kGreen});
  }
  if (d.summary && d.summary->NumberAt("noise_floor_percent") > 0) {
    o.lines.push_back({d.summary->NumberAt("noise_floor_percent"), "noise floor", kGrey});
  }
  std::string body = RenderSvgPlot(o, {{"e_rel", k, e, kBlue}, {"e_rel (markers)", k, e, kBlue, true},
                                       {"rolled back", rk, re, kRed, true}});
  PlotOptions q = o;
  q.y_label = "peak error (mm)";
  q.lines.clear();
  body += RenderSvgPlot(q, {{"peak error", k, p, kOrange}, {"peak error (markers)", k, p, kOrange, true},
                            {"rolled back", rk, rp, kRed, true}});
  return Figure("fig-convergence", "Convergence", body,
                "Each replay's error (log scale): it should fall to the tolerance line within a few "
                "iterations; red points were worse than the best so far and were discarded.");
}

// Up to `count` windows of `half` samples each side around the largest |e|, not overlapping.
std::vector<Eigen::Index> LargestErrors(const Eigen::VectorXd& e, const correction::EvaluationWindow& w,
                                        Eigen::Index half, int count) {
  std::vector<Eigen::Index> centres;
  for (int c = 0; c < count; ++c) {
    Eigen::Index best = -1;
    for (Eigen::Index i = w.begin; i < w.end; ++i) {
      bool near = false;
      for (const Eigen::Index j : centres) near = near || std::abs(i - j) < 2 * half;
      if (!near && (best < 0 || std::abs(e[i]) > std::abs(e[best]))) best = i;
    }
    if (best < 0) break;
    centres.push_back(best);
  }
  return centres;
}

bool HaveFinal(const Data& d) {
  return d.reference.size() > 0 && d.final_response.size() == d.reference.size() && d.fs > 0;
}

std::string TrackingFigure(const Data& d) {
  if (!HaveFinal(d)) {
    return Figure("fig-tracking", "Reference and final response",
                  Missing("the reference or a recorded response"), "Nothing was played to compare.");
  }
  const Eigen::VectorXd t = Times(d.reference.size(), d.fs);
  const Eigen::VectorXd r = d.reference * 1e3, y = d.final_response * 1e3;
  PlotOptions o;
  o.x_label = "time (s)";
  o.y_label = "displacement (mm)";
  const std::string label = "response (iteration " + std::to_string(d.final_index) + ")";
  std::string body = RenderSvgPlot(o, {{"reference", t, r, kBlue}, {label, t, y, kOrange, false, true}});
  const Eigen::VectorXd e = d.reference - d.final_response;
  const auto half = static_cast<Eigen::Index>(0.25 * d.fs);
  body += "<div class=\"zooms\">";
  for (const Eigen::Index c : LargestErrors(e, d.window, half, 3)) {
    const Eigen::Index b = std::max<Eigen::Index>(0, c - half);
    const Eigen::Index n = std::min<Eigen::Index>(d.reference.size(), c + half) - b;
    PlotOptions z;
    z.x_label = "time (s), around " + Fmt("%.3f", static_cast<double>(c) / d.fs) + " s";
    z.y_label = "displacement (mm)";
    z.width = 296;
    z.height = 220;
    const Eigen::VectorXd tz = Times(n, d.fs, b);
    body += RenderSvgPlot(z, {{"reference", tz, r.segment(b, n), kBlue},
                              {"response", tz, y.segment(b, n), kOrange, false, true}});
  }
  body += "</div>";
  return Figure("fig-tracking", "Reference and final response", body,
                "The whole record, then 0.5 s around the three largest errors of the final "
                "iteration: the two curves should lie on each other.");
}

std::string ErrorFigure(const Data& d) {
  if (!HaveFinal(d)) return Figure("fig-error", "Error over time", Missing("the reference or a recorded response"), "Nothing was played.");
  const Eigen::VectorXd t = Times(d.reference.size(), d.fs);
  std::vector<PlotSeries> s;
  if (d.first_response.size() == d.reference.size() && d.first_index != d.final_index) {
    s.push_back({"iteration " + std::to_string(d.first_index), t, (d.reference - d.first_response) * 1e3, kGrey});
  }
  s.push_back({"iteration " + std::to_string(d.final_index) + " (final)", t, (d.reference - d.final_response) * 1e3, kRed});
  PlotOptions o;
  o.x_label = "time (s)";
  o.y_label = "error r - y (mm)";
  return Figure("fig-error", "Error over time", RenderSvgPlot(o, s),
                "The tracking error of the first and the final replay: the final one should be "
                "small everywhere, not just on average; bursts mark where the rig is hardest to drive.");
}

std::string PsdFigure(const Data& d, const correction::WelchOptions& welch) {
  if (!HaveFinal(d) || d.window.size() < welch.segment_length) {
    return Figure("fig-psd", "Power spectral density", Missing("a final response of at least one Welch segment"), "No spectrum.");
  }
  const auto w = d.window;
  const Eigen::VectorXd r = d.reference.segment(w.begin, w.size());
  const Eigen::VectorXd y = d.final_response.segment(w.begin, w.size());
  const auto pr = correction::EstimatePsdWelch(r, d.fs, welch);
  const auto py = correction::EstimatePsdWelch(y, d.fs, welch);
  const auto pe = correction::EstimatePsdWelch(r - y, d.fs, welch);
  const Eigen::Index bins = pr.frequency_hz.size();
  auto tail = [&](const Eigen::VectorXd& v) { return Eigen::VectorXd(v.segment(1, bins - 1)); };
  PlotOptions o;
  o.x_label = "frequency (Hz)";
  o.y_label = "PSD (m^2/Hz)";
  o.log_x = true;
  o.log_y = true;
  o.height = 300;
  const Eigen::VectorXd f = tail(pr.frequency_hz);
  return Figure("fig-psd", "Power spectral density (Welch)",
                RenderSvgPlot(o, {{"reference", f, tail(pr.density), kBlue},
                                  {"final response", f, tail(py.density), kOrange, false, true},
                                  {"final error", f, tail(pe.density), kRed}}),
                "Where the energy is and where the error is left: the error's spectrum should lie "
                "well below the reference's across the band the reference occupies.");
}

Eigen::VectorXd UnwrappedPhaseDeg(const Eigen::VectorXcd& g) {
  Eigen::VectorXd p(g.size());
  double offset = 0.0, last = 0.0;
  for (Eigen::Index k = 0; k < g.size(); ++k) {
    const double a = std::arg(g[k]);
    if (k > 0) {
      const double d = a - last;
      if (d > std::numbers::pi) offset -= 2 * std::numbers::pi;
      if (d < -std::numbers::pi) offset += 2 * std::numbers::pi;
    }
    last = a;
    p[k] = (a + offset) * 180.0 / std::numbers::pi;
  }
  return p;
}

std::string BodeFigure(const Data& d, const correction::WelchOptions& welch) {
  if (d.id_u.size() < welch.segment_length || !(d.fs > 0)) {
    return Figure("fig-bode", "Model against the measured FRF", Missing("identification.csv"), "No identification run recorded.");
  }
  correction::FrfEstimate h1;
  try {
    h1 = correction::EstimateFrfH1(d.id_u, d.id_y, d.fs, welch);
  } catch (const std::exception& e) {
    return Figure("fig-bode", "Model against the measured FRF", Missing(std::string("H1: ") + e.what()), "No FRF.");
  }
  const Eigen::Index bins = h1.frequency_hz.size();
  const Eigen::VectorXd f = h1.frequency_hz.segment(1, bins - 1);
  auto db = [](const Eigen::VectorXcd& g) {
    Eigen::VectorXd m(g.size());
    for (Eigen::Index k = 0; k < g.size(); ++k) m[k] = 20 * std::log10(std::max(std::abs(g[k]), 1e-12));
    return m;
  };
  const Eigen::VectorXcd h = h1.response.segment(1, bins - 1);
  // H1 only where it is coherent: beyond the excitation's band it is noise over noise (tens of dB
  // and thousands of degrees) and would set the axes; the coherence plot shows where it ends.
  const double threshold = d.settings ? d.settings->coherence_threshold : 0.8;
  Eigen::VectorXd h_db = db(h), h_phase = UnwrappedPhaseDeg(h);
  const Eigen::VectorXd coherence = h1.coherence.segment(1, bins - 1);
  for (Eigen::Index k = 0; k < h.size(); ++k) {
    if (!(coherence[k] >= threshold)) {
      h_db[k] = std::numeric_limits<double>::quiet_NaN();
      h_phase[k] = std::numeric_limits<double>::quiet_NaN();
    }
  }
  std::vector<PlotSeries> mag = {{"H1 (coherent bins)", f, h_db, kBlue}};
  std::vector<PlotSeries> phase = {{"H1 (coherent bins)", f, h_phase, kBlue}};
  const std::string name = "model " + (d.model_spec.empty() ? std::string("G") : d.model_spec);
  if (d.model_g.size() > 1) {
    const Eigen::VectorXd mf = d.model_f.segment(1, d.model_f.size() - 1);
    const Eigen::VectorXcd mg = d.model_g.segment(1, d.model_g.size() - 1);
    mag.push_back({name, mf, db(mg), kOrange, false, true});
    phase.push_back({name, mf, UnwrappedPhaseDeg(mg), kOrange, false, true});
  }
  PlotOptions o;
  o.x_label = "frequency (Hz)";
  o.y_label = "|G| (dB, m/m)";
  o.log_x = true;
  std::string body = RenderSvgPlot(o, mag);
  o.y_label = "phase (deg)";
  body += RenderSvgPlot(o, phase);
  o.y_label = "coherence";
  o.y_min = 0;
  o.y_max = 1.05;
  o.height = 200;
  if (d.settings) o.lines.push_back({d.settings->coherence_threshold, "coherence threshold", kGrey});
  body += RenderSvgPlot(o, {{"coherence", f, h1.coherence.segment(1, bins - 1), kGreen}});
  if (d.model_g.size() <= 1) body += Missing("model_response.csv (the model's G): only H1 is drawn");
  return Figure("fig-bode", "Model against the measured FRF", body,
                "The inverted model should follow H1 where the coherence is high; where they part, "
                "the correction relies on iterations rather than on the model.");
}

std::string LimitsFigure(const Data& d) {
  if (d.final_drive.size() < 3 || !d.rig || !(d.fs > 0)) {
    return Figure("fig-limits", "Final drive and the rig's limits", Missing("drive_final.csv or rig.yaml"), "No drive to check.");
  }
  const core::RigLimits& lim = d.rig->limits;
  core::DriveCheckOptions check;
  const core::DrivePeaks peaks = core::DrivePeaksOf(d.final_drive, d.fs, check);
  const Eigen::Index n = d.final_drive.size();
  const Eigen::VectorXd t = Times(n, d.fs);
  PlotOptions o;
  o.x_label = "time (s)";
  o.y_label = "drive (mm)";
  o.lines = {{lim.stroke_m * 1e3, "+stroke", kRed}, {-lim.stroke_m * 1e3, "-stroke", kRed}};
  std::string body = RenderSvgPlot(o, {{"final drive", t, d.final_drive * 1e3, kBlue}});
  const Eigen::VectorXd v = (d.final_drive.tail(n - 1) - d.final_drive.head(n - 1)) * d.fs;
  PlotOptions ov;
  ov.x_label = "time (s)";
  ov.y_label = "velocity (m/s)";
  ov.lines = {{lim.velocity_m_s, "+velocity limit", kRed}, {-lim.velocity_m_s, "-velocity limit", kRed}};
  body += RenderSvgPlot(ov, {{"drive velocity (differences)", Times(n - 1, d.fs), v, kBlue}});
  auto margin = [](double peak, double limit) {
    return limit > 0 ? Fmt("%.1f", 100.0 * (1.0 - peak / limit)) + " %" : std::string("not checked");
  };
  body += "<table class=\"limits\"><tr><th>quantity</th><th>peak</th><th>limit</th><th>margin left</th></tr>";
  body += "<tr><td>stroke</td><td>" + Fmt("%.3f", peaks.stroke_m * 1e3) + " mm</td><td>" +
          Fmt("%.1f", lim.stroke_m * 1e3) + " mm</td><td>" + margin(peaks.stroke_m, lim.stroke_m) + "</td></tr>";
  body += "<tr><td>velocity</td><td>" + Fmt("%.3f", peaks.velocity_m_s) + " m/s</td><td>" +
          Fmt("%.2f", lim.velocity_m_s) + " m/s</td><td>" + margin(peaks.velocity_m_s, lim.velocity_m_s) + "</td></tr>";
  body += "<tr><td>acceleration</td><td>" + Fmt("%.2f", peaks.acceleration_m_s2) + " m/s^2</td><td>" +
          (lim.acceleration_m_s2 > 0 ? Fmt("%.1f", lim.acceleration_m_s2) + " m/s^2" : std::string("not set")) +
          "</td><td>" + margin(peaks.acceleration_m_s2, lim.acceleration_m_s2) + "</td></tr></table>";
  return Figure("fig-limits", "Final drive and the rig's limits", body,
                "The drive the rig will play, from rest and back, against its stroke and velocity "
                "limits (by the same differences as the drive check): the margin is what is left.");
}

std::string FatigueFigure(const Data& d) {
  if (!HaveFinal(d)) return Figure("fig-fatigue", "Fatigue equivalence", Missing("the reference or a final response"), "Nothing to compare.");
  const auto w = d.window;
  const Eigen::VectorXd r = d.reference.segment(w.begin, w.size());
  const Eigen::VectorXd y = d.final_response.segment(w.begin, w.size());
  const correction::FatigueComparison c = correction::CompareFatigue(y, r);
  // Range spectra: cumulative cycles with a range >= S.
  auto spectrum = [](const Eigen::VectorXd& x, Eigen::VectorXd* n, Eigen::VectorXd* s) {
    std::vector<correction::RainflowCycle> cycles = correction::RainflowCount(x);
    std::sort(cycles.begin(), cycles.end(), [](const auto& a, const auto& b) { return a.range > b.range; });
    n->resize(static_cast<Eigen::Index>(cycles.size()));
    s->resize(n->size());
    double total = 0;
    for (std::size_t i = 0; i < cycles.size(); ++i) {
      total += cycles[i].count;
      (*n)[static_cast<Eigen::Index>(i)] = total;
      (*s)[static_cast<Eigen::Index>(i)] = cycles[i].range * 1e3;
    }
  };
  Eigen::VectorXd nr, sr, ny, sy;
  spectrum(r, &nr, &sr);
  spectrum(y, &ny, &sy);
  PlotOptions o;
  o.x_label = "cumulative cycles with a range >= S";
  o.y_label = "rainflow range S (mm)";
  o.log_x = true;
  o.log_y = true;
  std::string body = RenderSvgPlot(o, {{"reference", nr, sr, kBlue}, {"final response", ny, sy, kOrange, false, true}});
  body += "<table class=\"fatigue\"><tr><th>Basquin slope m</th><th>pseudo-damage ratio response/reference</th></tr>";
  for (int k = 0; k < 3; ++k) {
    body += "<tr><td>" + Fmt("%.0f", correction::FatigueComparison::kSlopes[k]) + "</td><td data-key=\"fatigue.damage_ratio." +
            std::to_string(k) + "\" data-value=\"" + Exact(c.damage_ratio[k]) + "\">" + Fmt("%.4f", c.damage_ratio[k]) + "</td></tr>";
  }
  body += "<tr><td>cycles (reference / response)</td><td>" + Fmt("%.1f", c.reference_cycles) + " / " +
          Fmt("%.1f", c.response_cycles) + "</td></tr></table>";
  const double lo = std::min(r.minCoeff(), y.minCoeff()), hi = std::max(r.maxCoeff(), y.maxCoeff());
  const Eigen::VectorXd levels = Eigen::VectorXd::LinSpaced(121, lo, hi);
  PlotOptions l;
  l.x_label = "level (mm)";
  l.y_label = "upward crossings";
  l.log_y = true;
  body += RenderSvgPlot(l, {{"reference", levels * 1e3, correction::UpCrossings(r, levels), kBlue},
                            {"final response", levels * 1e3, correction::UpCrossings(y, levels), kOrange, false, true}});
  return Figure("fig-fatigue", "Fatigue equivalence", body,
                "Does the response do the reference's damage? Ratios near 1 for m = 3, 5 and 10 "
                "(rainflow per ASTM E1049-85, Miner's sum of S^m) and matching range and "
                "level-crossing spectra say yes; m = 10 weighs the largest cycles most.");
}

}  // namespace

std::string CampaignReportXhtml(const std::string& dir, const ReportContext& context) {
  if (!fs::is_directory(dir)) throw std::invalid_argument("report: no campaign directory " + dir);
  Data d = Load(dir, context);
  const correction::WelchOptions welch = d.settings ? d.settings->welch : correction::WelchOptions{};
  std::string figures;
  auto add = [&](const std::string& what, const std::function<std::string()>& f) {
    try {
      figures += f();
    } catch (const std::exception& e) {
      d.notes.push_back(what + ": " + e.what());
    }
  };
  add("summary", [&] { return SummaryFigure(d); });
  add("convergence", [&] { return ConvergenceFigure(d); });
  add("tracking", [&] { return TrackingFigure(d); });
  add("error", [&] { return ErrorFigure(d); });
  add("psd", [&] { return PsdFigure(d, welch); });
  add("bode", [&] { return BodeFigure(d, welch); });
  add("limits", [&] { return LimitsFigure(d); });
  add("fatigue", [&] { return FatigueFigure(d); });
  const bool good = d.outcome == "converged" || d.outcome == "at_floor" || d.outcome == "stalled" ||
                    d.outcome == "max_iterations";
  std::string html;
  html += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!DOCTYPE html>\n";
  html += "<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\" xml:lang=\"en\"><head><meta charset=\"UTF-8\"/>";
  html += "<title>rigloop campaign report: " + XmlEscape(fs::path(dir).filename().string()) + "</title>";
  html += "<style>body{font-family:sans-serif;margin:1.5em;max-width:960px;color:#222}"
          "figure{margin:0 0 2em 0;border-top:1px solid #ccc}figcaption{font-style:italic;color:#444}"
          "table{border-collapse:collapse;margin:.5em 0}th,td{border:1px solid #ccc;padding:2px 8px;text-align:left}"
          ".outcome{padding:.6em;font-size:1.2em}.good{background:#e5f5e0}.bad{background:#fde0dd}"
          ".missing{color:#a00}.zooms svg{margin-right:4px}</style></head><body>\n";
  html += "<h1>Campaign report: " + XmlEscape(fs::path(dir).filename().string()) + "</h1>\n";
  html += "<p class=\"outcome " + std::string(good ? "good" : "bad") + "\" id=\"outcome\">Outcome: <b>" +
          XmlEscape(d.outcome) + "</b>" + (d.message.empty() ? "" : ": " + XmlEscape(Unprefixed(d.message, d.outcome))) + "</p>\n";
  if (!d.notes.empty()) {
    html += "<ul class=\"notes\">";
    for (const std::string& n : d.notes) html += "<li>" + XmlEscape(n) + "</li>";
    html += "</ul>\n";
  }
  html += figures;
  html += "<p class=\"footer\">Directory " + XmlEscape(dir) + ". Plots are decimated for drawing "
          "(min/max per bucket); every figure is computed on the full records.</p></body></html>\n";
  return html;
}

std::string WriteCampaignReport(const std::string& dir, const ReportContext& context, std::string out_file) {
  if (out_file.empty()) out_file = dir + "/report.html";
  io::WriteFileAtomically(out_file, CampaignReportXhtml(dir, context));
  return out_file;
}

}  // namespace rigloop::services::report
