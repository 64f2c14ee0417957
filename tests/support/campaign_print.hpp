// One multi-channel campaign's result as the campaign tests print it: the model and its
// convergence check, every iteration's e_rel per controlled channel (%), and how it ended.
#pragma once

#include <iostream>
#include <string>

#include "services/campaign/multi_channel_campaign.hpp"

namespace rigloop::testing {

inline void PrintCampaign(const std::string& name, const services::MultiChannelCampaignResult& r) {
  std::cout << "[" << name << "] model " << r.model << ", " << r.convergence_check.message << "\n";
  for (const auto& it : r.iterations) {
    std::cout << "[" << name << "]   iteration " << it.index
              << (it.rolled_back ? " (rolled back)" : "") << ":";
    for (double e : it.metrics.rel_rms_error_percent) std::cout << " " << e;
    std::cout << "\n";
  }
  std::cout << "[" << name << "] " << r.message << ", " << r.replays << " replays\n";
}

}  // namespace rigloop::testing
