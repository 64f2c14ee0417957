// The state-space and Hammerstein-Wiener model families of `rigloop identify`:
//   ss:n[,horizon=i][,weighting=n4sid|moesp|cva][,feedthrough=0|1]   subspace (SSIF(n))
//   ssest:n[, the same options]                                       PEM started from ss:n
//   hw:nb,nf,nk[,in=NL][,out=NL]  NL = none|sat|deadzone|pwl:K|poly:K|sigmoid:K
// Each family parses its own spec text (options are key=value fields) and checks it against
// the estimation data before anything is fitted.
#pragma once

#include <vector>

#include "services/cli/model_spec.hpp"

namespace rigloop::services::cli {

std::vector<ModelFamily> StateSpaceModelFamilies();

}  // namespace rigloop::services::cli
