// Demonstration generation with the scripted experts, and replay of a written dataset
// (the logic behind `mtpbench demos` and `mtpbench replay`; the CLI only parses flags).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sim/render/renderer.h"
#include "tasks/dataset_writer.h"
#include "tasks/env.h"

namespace mtp::tasks {

// Demonstration seeds stay below this; evaluation seeds start here.
inline constexpr std::uint64_t kFirstEvalSeed = 10000;

// The generator of the expert's own variation in the episode of `seed`, apart from the task's
// randomisation stream. Every tool that re-runs an expert episode (demos, render, video) uses it,
// so an episode of a seed is the same everywhere.
std::mt19937_64 ExpertRng(std::uint64_t seed);

// The expert episode of a seed, one step at a time: resets `env` on the seed, seeds the task's
// expert with ExpertRng(seed) and steps with its actions rounded to float32 (as the dataset
// stores them), so every tool that re-runs an expert episode (demos, render, video,
// flow-accuracy) steps exactly the dataset's episode of that seed.
//
// `action_noise` > 0 makes the episode DART-style (noise injection with recovery labels): every
// step executes the expert's action plus Gaussian noise of that standard deviation on the arm
// dimensions (action units, clipped to [-1, 1]; the gripper is not perturbed), while
// last_action() stays the expert's own action, the label. The expert is closed loop, so its
// labels are the corrections from the perturbed states a policy will also visit. The noise has
// its own stream, derived from `seed`, apart from the task's and the expert's.
class ExpertRunner {
 public:
  ExpertRunner(Env& env, std::uint64_t seed, double action_noise = 0.0);
  // The same with an explicit expert generator in place of ExpertRng(seed) (tests).
  ExpertRunner(Env& env, std::uint64_t seed, std::mt19937_64 expert_rng, double action_noise = 0.0);

  // The observation of the reset.
  const EnvObservation& reset_observation() const { return reset_obs_; }
  // Whether the episode has reached the env's max_episode_steps.
  bool done() const { return steps_ >= env_.max_episode_steps(); }
  // One control step with the expert's next action (call only while !done()).
  StepResult Step();
  // The expert's action of the last Step() (float32 values: the label), the action actually
  // stepped (differs only with action noise), and the number of steps so far.
  const Eigen::VectorXd& last_action() const { return action_; }
  const Eigen::VectorXd& last_executed() const { return executed_; }
  int steps() const { return steps_; }

 private:
  Env& env_;
  std::unique_ptr<Expert> expert_;
  EnvObservation reset_obs_;
  Eigen::VectorXd action_, executed_;
  double action_noise_ = 0.0;
  std::mt19937_64 noise_rng_;
  std::normal_distribution<double> noise_;
  int steps_ = 0;
};

// One expert episode on `seed` (ExpertRunner, with its `action_noise`), optionally recorded;
// with noise the record keeps the labels in `actions` and the stepped actions in
// `executed_actions`. The episode ends `extra_steps` after the first success or at
// max_episode_steps.
struct ExpertEpisode {
  bool success = false;
  int steps = 0;
  int first_success_step = -1;  // 1-based step of the first success, -1 if none
};
ExpertEpisode RunExpertEpisode(Env& env, std::uint64_t seed, int extra_steps,
                               EpisodeRecord* record = nullptr, double action_noise = 0.0);

// InputError unless 0 <= sigma <= 1 (the action noise's standard deviation, action units).
void CheckActionNoise(double sigma);

struct DemoConfig {
  std::string task = "PushCube";
  int episodes = 50;  // successful episodes to keep
  std::uint64_t seed_start = 0;
  std::string out_dir;
  bool force = false;              // overwrite an existing output folder
  int extra_steps = 2;             // steps recorded after the first success
  double action_noise = 0.0;       // DART noise std on the executed arm actions; 0 = off
  sim::WorldConfig world;          // the world the episodes are made in (recorded in the JSON)
  void Validate() const;           // InputError naming the bad field
  void Describe(ConfigFields* f);  // its fields for YAML (common/config_fields.h)
};

struct DemoStats {
  int kept = 0;
  int tried = 0;
  std::vector<std::uint64_t> failed_seeds;
  double mean_steps = 0.0;  // over kept episodes
  double seconds = 0.0;
  std::string h5_path;
};

// Checks the output folder: InputError if it exists and is not empty, unless `force`.
void CheckOutputFolder(const std::string& dir, bool force);

// Generates config.episodes successful expert episodes from consecutive seeds starting at
// seed_start (all < kFirstEvalSeed) and writes the dataset. `renderer` may be null (no rgb
// stored). `progress(kept, tried)` is called after every episode.
DemoStats GenerateDemos(const DemoConfig& config, sim::Renderer* renderer,
                        const std::function<void(int kept, int tried)>& progress = {});

// Replay of one episode: re-simulated from its first env_state with its actions.
struct ReplayEpisode {
  int episode_id = 0;
  double max_state_deviation = 0.0;  // max |replayed - stored| over all env_state entries
  bool stored_success = false;
  bool replayed_success = false;
};
// `expect_task` / `expect_control_mode` ("" = any) reject a dataset of another task or mode.
std::vector<ReplayEpisode> ReplayDataset(const std::string& h5_path,
                                         const std::string& expect_task = "",
                                         const std::string& expect_control_mode = "");

}  // namespace mtp::tasks
