// Reads demonstration datasets (tasks/dataset.h) from their HDF5 file and the JSON beside it.
// Part of mtp_tasks: the reader checks the stored dimensions against the task and the control
// mode, and takes the order of the stored world states from the task's World.
#pragma once

#include <string>

#include "tasks/dataset.h"

namespace mtp::tasks {

struct ReadOptions {
  std::string expect_task;          // "" = any; else InputError on another task's dataset
  std::string expect_control_mode;  // "" = any
  int max_episodes = -1;            // -1 = all
  bool load_rgb = true;
  bool load_env_states = false;
};

// Reads an .h5 dataset (and the JSON beside it). Throws InputError naming the file and the
// problem for a missing, truncated or corrupt file, missing datasets, wrong shapes, or a
// task/control-mode mismatch.
Dataset ReadDataset(const std::string& h5_path, const ReadOptions& options = {});

}  // namespace mtp::tasks
