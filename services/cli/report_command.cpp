// `rigloop report DIR [--out FILE.html]`: the campaign report of a campaign directory
// (services/report/campaign_report.hpp; a road simulator's: services/report/
// multi_channel_report.hpp), written atomically; prints the file's path.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "services/cli/commands.hpp"
#include "services/io/output_path.hpp"
#include "services/report/campaign_report.hpp"
#include "services/report/multi_channel_report.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {

void RegisterReportCommand(CLI::App& root, CommandContext& context) {
  struct Options {
    std::string dir, out;
  };
  auto options = std::make_shared<Options>();
  CLI::App* cmd = root.add_subcommand(
      "report",
      "Write the campaign report of DIR: one self-contained XHTML file with inline SVG plots "
      "(summary, convergence, tracking, error, PSD, model vs H1, drive vs limits, fatigue "
      "equivalence; a road simulator's campaign: summary, e_rel per channel by iteration, and "
      "per controlled channel tracking, PSD and fatigue equivalence, the kept drive per channel "
      "vs its limits). Every campaign writes DIR/report.html when it ends.");
  cmd->add_option("DIR", options->dir, "Campaign directory")->required();
  cmd->add_option("--out", options->out, "Output file (default DIR/report.html)");
  cmd->callback([options, &context] {
    ExitAtOnceOnStop();  // nothing here polls a stop flag: SIGINT/SIGTERM end it at once
    if (!options->out.empty()) io::RequireWritableFile("--out", options->out);
    // A road simulator's directory: the multi-channel report (services/report/multi_channel_report).
    std::cout << (report::IsMultiChannelCampaignDir(options->dir)
                      ? report::WriteMultiChannelReport(options->dir, options->out)
                      : report::WriteCampaignReport(options->dir, {}, options->out))
              << "\n";
    context.exit_code = 0;
  });
}

}  // namespace rigloop::services::cli
