#include "services/campaign/rig_port.hpp"

#include <stdexcept>

#include "rig_sim/plant.hpp"
#include "services/messages/drive_codec.hpp"

namespace rigloop::services {

ResponseRecord PlayOnPlant(rig_sim::Plant& plant, const DriveRecord& drive) {
  ResponseRecord response = ResponseTo(drive);
  try {
    rig_sim::PlayOptions options;
    options.noise_stream = drive.noise_stream;
    rig_sim::PlantResponse played = plant.Play(drive.drive_m, drive.sample_rate_hz, options);
    response.displacement_m = std::move(played.displacement_m);
    response.force_n = std::move(played.force_n);
    response.stroke_limit_hit = played.stroke_limit_hit;
    response.valve_saturated = played.valve_saturated;
  } catch (const std::invalid_argument& e) {
    response.rejected = true;
    response.error = e.what();
  }
  return response;
}

PlantRigPort::PlantRigPort(rig_sim::Plant& plant, std::string kind) : plant_(plant) {
  info_.rig_id = plant.rig_id();
  info_.kind = std::move(kind);
  info_.sample_rate_hz = plant.sample_rate_hz();
  info_.limits = plant.limits();
  info_.measurement_noise_rms_m = plant.measurement_noise_rms_m();
}

ResponseRecord PlantRigPort::Play(const DriveRecord& drive) { return PlayOnPlant(plant_, drive); }

}  // namespace rigloop::services
