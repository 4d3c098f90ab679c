// Demonstration datasets in ManiSkill's trajectory layout:
// trajectory.rgb.<control_mode>.bullet.h5 plus its JSON. This header is only the in-memory form
// the training code reads: the header-only target mtp_dataset, which is all that policy/ links
// of tasks/ (no Bullet, EGL or HDF5). The files are read by tasks/dataset_reader.h and written by
// tasks/dataset_writer.h (mtp_tasks).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/world_config.h"

namespace mtp::tasks {

// One episode. T = number of actions; observations have T + 1 entries (ManiSkill's layout).
struct EpisodeData {
  int episode_id = 0;
  std::uint64_t seed = 0;
  bool success = false;        // success at any step of the episode
  int num_steps = 0;           // T
  std::vector<float> actions;  // [T, action_dim]: the labels a policy learns
  // [T, action_dim] what was stepped, when demonstrations were made with action noise (the
  // labels are then the expert's corrections); empty when they equal the labels.
  std::vector<float> executed_actions;
  std::vector<std::uint8_t> rgb;    // [T + 1, height, width, 3]
  std::vector<float> state;         // [T + 1, state_dim]: qpos 9, qvel 9, tcp_pose 7 (+ goal 3)
  std::vector<bool> success_flags;  // [T]
  // Only with ReadOptions::load_env_states: [T + 1, env_state_dim] float64 world states, each
  // row the actors in DatasetInfo::actor_names order (13 values each) then the Panda (31).
  std::vector<double> env_states;
  // Never stored in the file: the renderer's exact flow [T, height, width, 2] float px, frame t ->
  // t + 1, filled by replaying the episode (eval::AttachGroundTruthFlow) for policies that train
  // on ground-truth flow; empty otherwise.
  std::vector<float> gt_flow;

  const float* action(int t, int action_dim) const { return actions.data() + t * action_dim; }
  // The action that was stepped at t: what a replay must step to reproduce the episode.
  const float* executed_action(int t, int action_dim) const {
    return (executed_actions.empty() ? actions.data() : executed_actions.data()) + t * action_dim;
  }
  const std::uint8_t* frame(int t, int height, int width) const {
    return rgb.data() + static_cast<size_t>(t) * height * width * 3;
  }
  const float* state_at(int t, int state_dim) const { return state.data() + t * state_dim; }
};

struct DatasetInfo {
  std::string task;          // "PushCube", ...
  std::string control_mode;  // "pd_ee_delta_pos", ...
  int action_dim = 0;
  int state_dim = 0;
  int height = 128;
  int width = 128;
  int max_episode_steps = 0;
  std::string env_id;                    // "PushCube-v1"
  std::vector<std::string> actor_names;  // env_states/actors/<name>, in world actor order
  int env_state_dim = 0;                 // 13 * actors + 31
  // The world the episodes were made in (the JSON's physics_yaml, read by sim::ReadStoredWorld;
  // a file without it is of the world of that time): replay and training take it from here.
  sim::WorldConfig world;
};

// One part of the agent state (EpisodeData::state), all of its values in one physical unit.
struct StateGroup {
  const char* name;
  int begin = 0, size = 0;
  // > 0: the part's span is this physical constant (a unit quaternion's component spans 2),
  // not the data's range.
  double fixed_range = 0.0;
};

// The parts of an agent state of `state_dim` values, in order: arm joint positions (7, rad),
// finger joints (2, m), arm joint velocities (7), finger velocities (2), TCP position (3, m),
// TCP orientation (4, quaternion wxyz), goal position (3, m; 28 values only). Empty for any other
// length (a state that is not this layout).
inline std::vector<StateGroup> AgentStateGroups(int state_dim) {
  if (state_dim != 25 && state_dim != 28) return {};
  std::vector<StateGroup> g = {{"arm_qpos", 0, 7}, {"finger_qpos", 7, 2},
                               {"arm_qvel", 9, 7}, {"finger_qvel", 16, 2},
                               {"tcp_pos", 18, 3}, {"tcp_quat", 21, 4, 2.0}};
  if (state_dim == 28) g.push_back({"goal_pos", 25, 3});
  return g;
}

struct Dataset {
  DatasetInfo info;
  std::vector<EpisodeData> episodes;
  std::string path;  // the .h5 file it was read from ("" if built in memory)
};

}  // namespace mtp::tasks
