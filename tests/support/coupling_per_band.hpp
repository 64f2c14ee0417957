// The coupling of a road simulator's G per band (docs/correction.md, "Coupling"): the H1 matrix
// (8192-sample segments, 0.125 Hz) of 60 s of pink noise (2 mm peak, flat below 0.5 Hz,
// 0-150 Hz) on every actuator, over the bins where every output's multiple coherence is >= 0.8;
// per bin c = max over i != j |G_ij| / sqrt(|G_ii| |G_jj|), the median per band (0-2, 2-20,
// 20-150 Hz) with the number of coherent bins. Shared by multi_axis_campaign_test (the body
// corners, the displacements) and comfort_campaign_test (the seat rails).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "correction/frf_matrix.hpp"
#include "correction/multi_channel_excitation.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "tests/support/road_rigs.hpp"

namespace rigloop::testing {

struct BandCoupling {
  double median = 0.0;
  int bins = 0;
};

inline std::vector<BandCoupling> CouplingPerBand(rig_sim::RoadSimulatorRig& rig,
                                                 const std::vector<std::string>& controlled) {
  const double fs = rig.sample_rate_hz();
  std::vector<correction::DriveChannelLimits> drives;
  std::vector<std::string> drive_names;
  for (const auto& d : rig.drive_channels()) {
    drives.push_back({d.name, d.limits});
    drive_names.push_back(d.name);
  }
  correction::ExcitationOptions e = services::MultiChannelCampaignSettings{}.excitation;
  e.sample_rate_hz = fs;
  e.duration_s = 60.0;
  e.level_m = 0.002;
  correction::ExcitationShape pink;
  pink.spectrum = correction::ExcitationSpectrum::kPink;
  const correction::MultiChannelExcitation x =
      correction::GenerateMultiChannelExcitation(e, drives, {}, pink);
  const rig_sim::MultiChannelResponse response = rig.Play(x.drive_m, fs, {998});
  Eigen::MatrixXd y(x.drive_m.rows(), static_cast<Eigen::Index>(controlled.size()));
  for (std::size_t i = 0; i < controlled.size(); ++i)
    y.col(static_cast<Eigen::Index>(i)) =
        response.samples.col(ResponseChannelIndex(rig, controlled[i]));
  correction::WelchOptions welch;
  welch.segment_length = 8192;
  const correction::FrfMatrixEstimate h1 =
      correction::EstimateFrfMatrixH1(x.drive_m, y, fs, drive_names, controlled, welch);
  const std::vector<std::pair<double, double>> bands = {{0.0, 2.0}, {2.0, 20.0}, {20.0, 150.0}};
  std::vector<BandCoupling> out;
  for (const auto& [lo, hi] : bands) {
    std::vector<double> c;
    for (Eigen::Index k = 0; k < h1.frequency_hz.size(); ++k) {
      const double f = h1.frequency_hz[k];
      if (f < lo || f >= hi || h1.excited[k] < 0.5 || h1.multiple_coherence.row(k).minCoeff() < 0.8)
        continue;
      const Eigen::MatrixXcd& g = h1.response[static_cast<std::size_t>(k)];
      double worst = 0.0;
      for (Eigen::Index i = 0; i < g.rows(); ++i) {
        for (Eigen::Index j = 0; j < g.cols(); ++j) {
          if (i != j)
            worst = std::max(worst,
                             std::abs(g(i, j)) / std::sqrt(std::abs(g(i, i)) * std::abs(g(j, j))));
        }
      }
      c.push_back(worst);
    }
    BandCoupling b;
    b.bins = static_cast<int>(c.size());
    if (!c.empty()) {
      std::nth_element(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(c.size() / 2), c.end());
      b.median = c[c.size() / 2];
    }
    out.push_back(b);
  }
  return out;
}

inline void PrintCoupling(const std::string& name, const std::vector<BandCoupling>& c) {
  std::cout << "[coupling] " << name << ": 0-2 Hz " << c[0].median << " (" << c[0].bins
            << " bins), 2-20 Hz " << c[1].median << " (" << c[1].bins << "), 20-150 Hz "
            << c[2].median << " (" << c[2].bins << ")\n";
}

}  // namespace rigloop::testing
