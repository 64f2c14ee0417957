// The report of a multi-channel campaign (a road simulator's directory,
// services/campaign/multi_channel_directory.hpp): one self-contained XHTML file (inline SVG, no
// script), the single-channel report's counterpart for what a multi-channel directory holds.
// Figures, in this order and with these ids:
//   fig-summary      rig, drive and controlled channels, method, coupling, model and its
//                    convergence check, outcome, replays, best iteration, rollbacks, wall time;
//                    per controlled channel its final e_rel and noise floor; the candidates
//   fig-convergence  e_rel (%) per controlled channel by iteration, log scale, the tolerance
//                    line, rolled-back iterations marked
//   fig-limits       the kept drive (drive_final.csv) per drive channel against that actuator's
//                    stroke, velocity and acceleration limits (core::DrivePeaksOf: the drive
//                    check's differences), the margin left
// The summary's numbers carry their exact values in data-value attributes (summary.json's,
// named by data-key); what is missing is listed and its figure says "Not available".
#pragma once

#include <string>

namespace rigloop::services::report {

// True when DIR/rig.yaml is a road simulator's (the directory is a multi-channel campaign's).
bool IsMultiChannelCampaignDir(const std::string& dir);

// @throws std::invalid_argument if `dir` is not a directory.
std::string MultiChannelReportXhtml(const std::string& dir);

// Writes it atomically to `out_file` (default DIR/report.html) and returns the path.
std::string WriteMultiChannelReport(const std::string& dir, std::string out_file = "");

}  // namespace rigloop::services::report
