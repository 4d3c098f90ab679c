#include "tasks/demos.h"

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "common/build_info.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/files.h"
#include "tasks/dataset_reader.h"
#include "tasks/registry.h"

namespace mtp::tasks {

namespace fs = std::filesystem;

std::mt19937_64 ExpertRng(std::uint64_t seed) {
  constexpr std::uint64_t kSalt = 0x9E3779B97F4A7C15ull;  // apart from the task's stream
  return std::mt19937_64(seed ^ kSalt);
}

namespace {

void AppendState(const sim::WorldState& s, EpisodeRecord* r) {
  for (size_t a = 0; a < s.actors.size(); ++a)
    r->actor_states[a].insert(r->actor_states[a].end(), s.actors[a].begin(), s.actors[a].end());
  r->robot_states.insert(r->robot_states.end(), s.robot.begin(), s.robot.end());
}

void AppendObs(const EnvObservation& o, EpisodeRecord* r) {
  for (int i = 0; i < o.qpos.size(); ++i) r->qpos.push_back(static_cast<float>(o.qpos[i]));
  for (int i = 0; i < o.qvel.size(); ++i) r->qvel.push_back(static_cast<float>(o.qvel[i]));
  for (int i = 0; i < o.tcp_pose.size(); ++i)
    r->tcp_pose.push_back(static_cast<float>(o.tcp_pose[i]));
  for (int i = 0; i < o.goal_pos.size(); ++i)
    r->goal_pos.push_back(static_cast<float>(o.goal_pos[i]));
  if (!o.rgb.empty()) {
    MTP_CHECK(o.rgb.type() == CV_8UC3 && o.rgb.isContinuous(), "rgb must be continuous CV_8UC3");
    r->rgb.insert(r->rgb.end(), o.rgb.data, o.rgb.data + o.rgb.total() * 3);
  }
}
}  // namespace

ExpertRunner::ExpertRunner(Env& env, std::uint64_t seed, double action_noise)
    : ExpertRunner(env, seed, ExpertRng(seed), action_noise) {}

ExpertRunner::ExpertRunner(Env& env, std::uint64_t seed, std::mt19937_64 expert_rng,
                           double action_noise)
    : env_(env),
      expert_(env.task().MakeExpert()),
      action_noise_(action_noise),
      noise_rng_(seed ^ 0xD1B54A32D192ED03ull),  // apart from the expert's stream
      noise_(0.0, action_noise > 0.0 ? action_noise : 1.0) {
  CheckActionNoise(action_noise);
  reset_obs_ = env_.Reset(seed);
  expert_->Reset(env_.world(), expert_rng);
}

StepResult ExpertRunner::Step() {
  MTP_CHECK(!done(), "expert episode stepped past max_episode_steps");
  // Actions are stored as float32: step with exactly the stored values so that replay from
  // the file reproduces the episode bit for bit.
  action_ = expert_->Act(env_.world()).cast<float>().cast<double>();
  executed_ = action_;
  if (action_noise_ > 0.0) {
    for (int i = 0; i + 1 < executed_.size(); ++i)  // the last dimension is the gripper
      executed_[i] = std::clamp(executed_[i] + noise_(noise_rng_), -1.0, 1.0);
    executed_ = executed_.cast<float>().cast<double>();
  }
  ++steps_;
  return env_.Step(executed_);
}

ExpertEpisode RunExpertEpisode(Env& env, std::uint64_t seed, int extra_steps, EpisodeRecord* record,
                               double action_noise) {
  ExpertRunner runner(env, seed, action_noise);
  if (record != nullptr) {
    *record = EpisodeRecord();
    record->seed = seed;
    record->action_dim = env.action_dim();
    record->actor_states.resize(env.world().num_actors());
    AppendState(env.reset_state(), record);
    AppendObs(runner.reset_observation(), record);
  }
  ExpertEpisode ep;
  for (int t = 0; !runner.done(); ++t) {
    StepResult r = runner.Step();
    const Eigen::VectorXd& action = runner.last_action();
    ep.steps = t + 1;
    if (r.success && ep.first_success_step < 0) ep.first_success_step = t + 1;
    ep.success = ep.success || r.success;
    if (record != nullptr) {
      for (int i = 0; i < action.size(); ++i)
        record->actions.push_back(static_cast<float>(action[i]));
      if (action_noise > 0.0)
        for (int i = 0; i < action.size(); ++i)
          record->executed_actions.push_back(static_cast<float>(runner.last_executed()[i]));
      record->success.push_back(r.success);
      record->terminated.push_back(r.success);
      record->truncated.push_back(r.truncated);
      AppendState(env.world().GetState(), record);
      AppendObs(r.obs, record);
    }
    if (ep.first_success_step > 0 && t + 1 >= ep.first_success_step + extra_steps) break;
  }
  if (record != nullptr) record->num_steps = ep.steps;
  return ep;
}

void CheckActionNoise(double sigma) {
  if (!(sigma >= 0.0 && sigma <= 1.0))  // also rejects NaN
    throw InputError(Msg("--action-noise must be in [0, 1] (action units), got ", sigma));
}

void DemoConfig::Describe(ConfigFields* f) {
  f->Add("task", &task);
  f->Add("episodes", &episodes);
  f->Add("seed_start", &seed_start);
  f->Add("out_dir", &out_dir);
  f->Add("force", &force);
  f->Add("extra_steps", &extra_steps);
  f->Add("action_noise", &action_noise);
  f->Section("world", &world);
}

void DemoConfig::Validate() const {
  world.Validate();
  MakeTask(task);
  if (episodes <= 0) throw InputError(Msg("--episodes must be > 0, got ", episodes));
  if (seed_start >= kFirstEvalSeed)
    throw InputError(Msg("--seed-start must be < ", kFirstEvalSeed, " (seeds from ", kFirstEvalSeed,
                         " on are evaluation seeds), got ", seed_start));
  if (out_dir.empty()) throw InputError("--out must name an output folder");
  if (extra_steps < 0) throw InputError(Msg("extra_steps must be >= 0, got ", extra_steps));
  CheckActionNoise(action_noise);
}

void CheckOutputFolder(const std::string& dir, bool force) {
  std::error_code ec;
  mtp::CheckOutputFolder(dir, Msg("output '", dir, "'"));
  if (!fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec))
    throw InputError(Msg("output '", dir, "' exists and is not a folder"));
  if (!fs::is_empty(dir, ec) && !force)
    throw InputError(Msg("output folder '", dir,
                         "' already exists and is not empty "
                         "(use --force to overwrite)"));
}

DemoStats GenerateDemos(const DemoConfig& config, sim::Renderer* renderer,
                        const std::function<void(int, int)>& progress) {
  config.Validate();
  CheckOutputFolder(config.out_dir, config.force);
  std::error_code ec;
  fs::create_directories(config.out_dir, ec);
  if (ec) throw SystemError(Msg("cannot create '", config.out_dir, "': ", ec.message()));

  const auto t0 = std::chrono::steady_clock::now();
  EnvConfig env_config;
  env_config.task = config.task;
  env_config.world = config.world;
  Env env(env_config, renderer);
  DatasetInfo info;
  info.task = env.task().name();
  info.env_id = env.task().env_id();
  info.control_mode = env.control_mode();
  info.action_dim = env.action_dim();
  info.max_episode_steps = env.max_episode_steps();
  info.world = env.config().world;
  const sim::Camera cam = env.task().policy_camera();
  info.height = cam.height;
  info.width = cam.width;
  for (int a = 0; a < env.world().num_actors(); ++a)
    info.actor_names.push_back(env.world().actor_name(a));
  DatasetWriter writer(config.out_dir, info);

  DemoStats stats;
  std::vector<std::uint64_t> tried_seeds;
  double steps_sum = 0;
  EpisodeRecord record;
  for (std::uint64_t seed = config.seed_start; stats.kept < config.episodes; ++seed) {
    if (seed >= kFirstEvalSeed)
      throw InputError(Msg("only ", stats.kept, " of ", config.episodes,
                           " successful episodes from demonstration seeds ", config.seed_start,
                           "..", kFirstEvalSeed - 1));
    const ExpertEpisode ep =
        RunExpertEpisode(env, seed, config.extra_steps, &record, config.action_noise);
    ++stats.tried;
    tried_seeds.push_back(seed);
    if (ep.success) {
      record.episode_id = stats.kept;
      writer.Add(record);
      ++stats.kept;
      steps_sum += ep.steps;
    } else {
      stats.failed_seeds.push_back(seed);
    }
    if (progress) progress(stats.kept, stats.tried);
  }
  stats.mean_steps = stats.kept > 0 ? steps_sum / stats.kept : 0.0;
  nlohmann::json extra;
  extra["source_type"] = "scripted_expert";
  extra["source_desc"] = "mtpbench closed-loop privileged-state scripted expert (" + info.task +
                         "), Bullet physics; only successful episodes kept";
  extra["seeds_tried"] = tried_seeds;
  extra["seeds_failed"] = stats.failed_seeds;
  extra["rgb"] = renderer != nullptr;
  extra["action_noise"] = config.action_noise;
  extra["commit"] = BuildCommit();  // what made the data (the world: DatasetInfo::world)
  stats.h5_path = writer.Finish(extra);
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return stats;
}

std::vector<ReplayEpisode> ReplayDataset(const std::string& h5_path, const std::string& expect_task,
                                         const std::string& expect_control_mode) {
  ReadOptions opt;
  opt.expect_task = expect_task;
  opt.expect_control_mode = expect_control_mode;
  opt.load_rgb = false;
  opt.load_env_states = true;
  const Dataset d = ReadDataset(h5_path, opt);
  EnvConfig cfg;
  cfg.task = d.info.task;
  cfg.control_mode = d.info.control_mode;
  cfg.world = d.info.world;
  Env env(cfg, nullptr);
  const int n_actors = static_cast<int>(d.info.actor_names.size());
  if (n_actors != env.world().num_actors())
    throw InputError(Msg("dataset '", h5_path, "' has ", n_actors, " actors, task ", cfg.task,
                         " has ", env.world().num_actors()));
  const int sd = d.info.env_state_dim;
  auto row_to_state = [&](const EpisodeData& e, int t) {
    sim::WorldState s;
    s.actors.resize(n_actors);
    const double* row = e.env_states.data() + static_cast<size_t>(t) * sd;
    for (int a = 0; a < n_actors; ++a)
      for (int c = 0; c < 13; ++c) s.actors[a][c] = row[a * 13 + c];
    for (int c = 0; c < 31; ++c) s.robot[c] = row[n_actors * 13 + c];
    // The stored first state comes straight from a reset, whose drive targets equal qpos.
    for (int c = 0; c < 9; ++c) s.drive_targets[c] = s.robot[13 + c];
    return s;
  };
  std::vector<ReplayEpisode> out;
  for (const auto& e : d.episodes) {
    ReplayEpisode r;
    r.episode_id = e.episode_id;
    r.stored_success = e.success;
    env.Reset(e.seed);  // sets the task's episode state (latches) for this episode
    EnvState s = env.GetState();
    s.world = row_to_state(e, 0);
    env.SetState(s);
    for (int t = 0; t < e.num_steps; ++t) {
      Eigen::VectorXd a(d.info.action_dim);
      for (int i = 0; i < d.info.action_dim; ++i) a[i] = e.executed_action(t, d.info.action_dim)[i];
      const StepResult res = env.Step(a);
      r.replayed_success = r.replayed_success || res.success;
      const sim::WorldState now = env.world().GetState();
      const sim::WorldState ref = row_to_state(e, t + 1);
      for (int k = 0; k < n_actors; ++k)
        for (int c = 0; c < 13; ++c)
          r.max_state_deviation =
              std::max(r.max_state_deviation, std::abs(now.actors[k][c] - ref.actors[k][c]));
      for (int c = 0; c < 31; ++c)
        r.max_state_deviation =
            std::max(r.max_state_deviation, std::abs(now.robot[c] - ref.robot[c]));
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace mtp::tasks
