// The campaign report: one self-contained XHTML file (inline SVG, no script, nothing fetched)
// from a campaign directory (services/campaign/campaign_directory.hpp), what a test engineer
// signs a drive off with. It says how the campaign ended and shows what the directory holds;
// a figure whose files are missing says which. Figures (each with axes, units, legend and a
// one-line caption), in this order and with these ids:
//   fig-summary      rig, reference, method and model, outcome, iterations, replays, errors,
//                    noise floor, wall time; the candidate models and their fits
//   fig-convergence  e_rel (%) and peak error (mm) per iteration, log scale, tolerance line,
//                    rolled-back iterations marked
//   fig-tracking     reference and final response, whole record and zooms at the largest errors
//   fig-error        error r - y over time, first and final iteration
//   fig-psd          Welch PSD of reference, final response and final error
//   fig-bode         the chosen model's G against the identification run's H1, and coherence
//   fig-limits       the final drive against the rig's stroke, velocity and acceleration limits
//   fig-fatigue      rainflow range spectra, pseudo-damage ratios (m = 3, 5, 10), level crossings
// The numbers of the summary table carry their exact values in data-value attributes (the same
// numbers as summary.json). Metrics come from correction/ (fatigue, psd, frf, error_metrics);
// only what is drawn is decimated.
#pragma once

#include <optional>
#include <string>

#include "services/campaign/campaign_outcome.hpp"

namespace rigloop::services::report {

// What the caller knows that the directory may not say: a campaign that failed over a
// resumable directory writes no summary.json, so its outcome and message come from here.
struct ReportContext {
  std::optional<CampaignOutcome> outcome;
  std::string message;
};

// The report's XHTML text for campaign directory `dir`.
// @throws std::invalid_argument if `dir` is not a directory.
std::string CampaignReportXhtml(const std::string& dir, const ReportContext& context = {});

// Writes it atomically to `out_file` (default DIR/report.html) and returns the path.
// @throws as CampaignReportXhtml; std::runtime_error if it cannot be written.
std::string WriteCampaignReport(const std::string& dir, const ReportContext& context = {},
                                std::string out_file = "");

}  // namespace rigloop::services::report
