// Writes demonstration datasets in ManiSkill's trajectory layout:
//   <dir>/trajectory.rgb.<control_mode>.bullet.h5 with one group traj_<i> per episode:
//     actions [T, A] f32; terminated, truncated, success [T] bool (HDF5 enum, as h5py writes);
//     env_states/actors/<name> [T+1, 13] f64; env_states/articulations/panda [T+1, 31] f64;
//     obs/sensor_data/base_camera/rgb [T+1, H, W, 3] u8; obs/agent/qpos, qvel [T+1, 9] f32;
//     obs/extra/tcp_pose [T+1, 7] f32; obs/extra/goal_pos [T+1, 3] f32 (tasks that observe it).
//   <dir>/trajectory.rgb.<control_mode>.bullet.json with env_info, episodes, source_type, ...
// Both files are written under temporary names and renamed into place by Finish(), so a crash
// never leaves a half-written file under the final name. env_states are stored as float64
// (ManiSkill uses float32) so that replay from a stored state is exact.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tasks/dataset.h"

namespace mtp::tasks {

// The file names of a dataset made with `control_mode`.
std::string DatasetH5Name(const std::string& control_mode);
// h5 path -> the JSON path beside it (same stem).
std::string DatasetJsonPath(const std::string& h5_path);

// One episode as recorded while stepping the env.
struct EpisodeRecord {
  int episode_id = 0;
  std::uint64_t seed = 0;
  int num_steps = 0;  // T
  int action_dim = 0;
  std::vector<float> actions;  // [T, A]: the expert's labels
  // [T, A], only when action noise made the stepped actions differ from the labels; empty
  // otherwise (then the labels are what was stepped).
  std::vector<float> executed_actions;
  std::vector<std::uint8_t> terminated;           // [T] 0/1
  std::vector<std::uint8_t> truncated;            // [T]
  std::vector<std::uint8_t> success;              // [T]
  std::vector<std::vector<double>> actor_states;  // [actor][(T+1) * 13]
  std::vector<double> robot_states;               // [(T+1) * 31]
  std::vector<std::uint8_t> rgb;                  // [(T+1) * H * W * 3]; empty = no rgb stored
  std::vector<float> qpos, qvel;                  // [(T+1) * 9]
  std::vector<float> tcp_pose;                    // [(T+1) * 7]
  std::vector<float> goal_pos;                    // [(T+1) * 3] or empty
};

class DatasetWriter {
 public:
  // Opens <dir>/<DatasetH5Name(info.control_mode)> under a temporary name. `info` must name
  // the task, control mode, image size, actor names and max steps.
  DatasetWriter(const std::string& dir, const DatasetInfo& info);
  ~DatasetWriter();  // removes the temporary files unless Finish() ran
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Appends one episode as group traj_<episode_id>. Checks the array sizes (MTP_CHECK).
  void Add(const EpisodeRecord& episode);
  // Closes the file, writes the JSON (env_info + episodes from Add() + `extra` keys merged at
  // top level) and renames both into place. Returns the final .h5 path.
  std::string Finish(const nlohmann::json& extra = nlohmann::json::object());

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mtp::tasks
