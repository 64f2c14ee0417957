#include "rig_sim/plant.hpp"

// The interface is header-only; this unit anchors the library until the plants land.
