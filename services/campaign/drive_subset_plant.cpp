#include "services/campaign/drive_subset_plant.hpp"

#include <stdexcept>

namespace rigloop::services {

DriveSubsetPlant::DriveSubsetPlant(rig_sim::MultiChannelPlant& plant,
                                   const std::vector<std::string>& drives)
    : plant_(plant) {
  if (drives.empty()) throw std::invalid_argument("drives: no drive channel named");
  const auto& all = plant.drive_channels();
  for (const std::string& name : drives) {
    Eigen::Index found = -1;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (all[i].name == name) found = static_cast<Eigen::Index>(i);
    }
    if (found < 0) {
      throw std::invalid_argument("drives: the rig " + plant.rig_id() + " has no drive channel '" +
                                  name + "'");
    }
    columns_.push_back(found);
    drives_.push_back(all[static_cast<std::size_t>(found)]);
  }
}

rig_sim::MultiChannelResponse DriveSubsetPlant::Play(const Eigen::MatrixXd& drives,
                                                     double sample_rate_hz,
                                                     const rig_sim::PlayOptions& options) {
  if (drives.cols() != static_cast<Eigen::Index>(columns_.size())) {
    throw std::invalid_argument("drive refused: " + std::to_string(drives.cols()) +
                                " columns for " + std::to_string(columns_.size()) +
                                " drive channels");
  }
  Eigen::MatrixXd all = Eigen::MatrixXd::Zero(
      drives.rows(), static_cast<Eigen::Index>(plant_.drive_channels().size()));
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    all.col(columns_[i]) = drives.col(static_cast<Eigen::Index>(i));
  }
  return plant_.Play(all, sample_rate_hz, options);
}

}  // namespace rigloop::services
