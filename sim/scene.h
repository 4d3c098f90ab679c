// The scene description the renderer draws (MuJoCo's mjvScene layer): built once from the world
// (geometry and colours never change during an episode), plus per-frame body poses. Code that
// only needs this description runs without a GL context.
#pragma once

#include <string>
#include <vector>

#include "sim/types.h"

namespace mtp::sim {

struct SceneBody {
  std::string name;         // "table", "ground", "cube", "panda/panda_link3", ...
  int segmentation_id = 0;  // > 0; 0 is reserved for the background
  std::vector<VisualGeom> geoms;
};

struct SceneDescription {
  std::vector<SceneBody> bodies;
};

// Pose of each body of a SceneDescription, same order, for one frame.
using ScenePoses = std::vector<Pose>;

}  // namespace mtp::sim
