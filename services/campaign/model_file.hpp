// A campaign's model.json read back, so that a later campaign on the same rig and specimen can
// invert it without an identification replay (`rigloop campaign --model FILE`), and a resumed
// campaign of that kind finds its model again. model.json is the chosen candidate's
// rigloop.identify/1 object plus "sample_rate_hz" (the rate it was fitted at); its coefficients
// are written with 17 significant digits, so the G rebuilt here is the G the first campaign
// inverted.
//   polynomial families (arx, armax, oe, bj, pem, iv4, ararx) and hw (its linear block):
//     "nk", "A", "B", "C", "D", "F" (SISO; A, C, D, F default to [1], as hw writes only B and F);
//   state space (ss, ssest): "order", "A" (n x n), "B" (n x 1), "C" (1 x n), "D" (1 x 1), "K"
//     (n x 1), "x0" (n), matrices as arrays of rows.
#pragma once

#include <string>

#include "services/campaign/identifier_port.hpp"
#include "services/io/json_reader.hpp"

namespace rigloop::services {

struct SavedModel {
  std::string spec;          // "arx:10,6,1"
  double fit = 0.0;          // its validation simulation fit, % (0 when the file has none)
  std::string json;          // the model object as read (written again as the new DIR/model.json)
  ModelCoefficients coefficients;
};

// Parses the model object `json_text`; `source` names it in messages. With `sample_rate_hz` > 0
// the model's rate must be the same (core::SameSampleRate); 0 skips that check (--attach, where
// the rig's rate is learnt by the corrector, which checks again).
// @throws std::invalid_argument "<source>: ..." naming the problem: not JSON, not an object, no
//         spec, an frf campaign's summary (no model to invert), a failed fit, no sample_rate_hz,
//         another rate ("the model was fitted at 2048 Hz, the rig runs at 1024 Hz"), a missing or
//         non-finite coefficient, shapes that do not make a SISO model, or a G that is not finite.
SavedModel ParseSavedModel(const std::string& json_text, const std::string& source,
                           double sample_rate_hz);
// The file at `path` (one line naming it when it cannot be read), as ParseSavedModel.
SavedModel LoadSavedModel(const std::string& path, double sample_rate_hz);

// `json_text` parsed as a JSON object (a model.json of one channel or several).
// @throws std::invalid_argument "<source>: not a model.json: ..." for malformed JSON or another
//         value than an object.
io::JsonValue ParseModelObject(const std::string& json_text, const std::string& source);

// `model_json` (a model object, "{...}") with "sample_rate_hz" as its first member.
std::string WithSampleRate(const std::string& model_json, double sample_rate_hz);

}  // namespace rigloop::services
