// HDF5 (C API) writer and reader of ManiSkill-layout trajectory files.
#include "tasks/dataset_reader.h"

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

#include "common/error.h"
#include "common/files.h"
#include "sim/controller.h"
#include "tasks/dataset_writer.h"
#include "tasks/registry.h"

namespace mtp::tasks {

namespace fs = std::filesystem;

namespace {

// Owns one HDF5 id and closes it with the right function.
class H5Id {
 public:
  H5Id() = default;
  H5Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  H5Id(H5Id&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  H5Id& operator=(H5Id&& o) noexcept {
    Reset();
    id_ = o.id_;
    close_ = o.close_;
    o.id_ = -1;
    return *this;
  }
  ~H5Id() { Reset(); }
  void Reset() {
    if (id_ >= 0 && close_ != nullptr) close_(id_);
    id_ = -1;
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

// HDF5 prints its error stack to stderr by default; our errors carry their own one-line text.
void SilenceHdf5() {
  static bool done = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)done;
}

// h5py's bool type: an 8-bit enum FALSE = 0, TRUE = 1.
H5Id BoolType() {
  H5Id t(H5Tenum_create(H5T_NATIVE_INT8), H5Tclose);
  signed char v = 0;
  H5Tenum_insert(t.get(), "FALSE", &v);
  v = 1;
  H5Tenum_insert(t.get(), "TRUE", &v);
  return t;
}

H5Id MakeGroup(hid_t parent, const std::string& name) {
  H5Id g(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.ok()) throw SystemError(Msg("HDF5: cannot create group '", name, "'"));
  return g;
}

// Writes a dataset of `dims` with memory type `mem_type`; `chunk_rows` > 0 chunks along dim 0
// with deflate level 1 (used for images).
void WriteArray(hid_t parent, const std::string& name, hid_t file_type, hid_t mem_type,
                const std::vector<hsize_t>& dims, const void* data, hsize_t chunk_rows = 0) {
  H5Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  H5Id plist(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (chunk_rows > 0 && dims[0] > 0 && H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) {
    std::vector<hsize_t> chunk = dims;
    chunk[0] = std::min(chunk_rows, dims[0]);
    H5Pset_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(plist.get(), 1);
  }
  H5Id ds(H5Dcreate2(parent, name.c_str(), file_type, space.get(), H5P_DEFAULT, plist.get(),
                     H5P_DEFAULT),
          H5Dclose);
  if (!ds.ok()) throw SystemError(Msg("HDF5: cannot create dataset '", name, "'"));
  if (H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw SystemError(Msg("HDF5: cannot write dataset '", name, "'"));
}

}  // namespace

std::string DatasetH5Name(const std::string& control_mode) {
  return "trajectory.rgb." + control_mode + ".bullet.h5";
}

std::string DatasetJsonPath(const std::string& h5_path) {
  fs::path p(h5_path);
  p.replace_extension(".json");
  return p.string();
}

// ---- Writer ---------------------------------------------------------------------------------

struct DatasetWriter::Impl {
  DatasetInfo info;
  std::string h5_path, h5_tmp, json_path, json_tmp;
  H5Id file;
  H5Id bool_type;
  nlohmann::json episodes = nlohmann::json::array();
  bool finished = false;
};

DatasetWriter::DatasetWriter(const std::string& dir, const DatasetInfo& info)
    : impl_(std::make_unique<Impl>()) {
  SilenceHdf5();
  impl_->info = info;
  impl_->h5_path = (fs::path(dir) / DatasetH5Name(info.control_mode)).string();
  RemoveStaleTemps(impl_->h5_path);  // what a killed writer left
  impl_->h5_tmp = TempPathFor(impl_->h5_path);
  impl_->json_path = DatasetJsonPath(impl_->h5_path);
  RemoveStaleTemps(impl_->json_path);
  impl_->json_tmp = TempPathFor(impl_->json_path);
  impl_->file =
      H5Id(H5Fcreate(impl_->h5_tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!impl_->file.ok())
    throw SystemError(Msg("cannot create '", impl_->h5_tmp, "': ", std::strerror(errno)));
  impl_->bool_type = BoolType();
}

DatasetWriter::~DatasetWriter() {
  if (impl_ && !impl_->finished) {
    impl_->file.Reset();
    std::remove(impl_->h5_tmp.c_str());
    std::remove(impl_->json_tmp.c_str());
  }
}

void DatasetWriter::Add(const EpisodeRecord& e) {
  const DatasetInfo& info = impl_->info;
  const hsize_t t = e.num_steps;
  const hsize_t t1 = t + 1;
  MTP_CHECK(e.actions.size() == t * e.action_dim, "actions size");
  MTP_CHECK(e.executed_actions.empty() || e.executed_actions.size() == e.actions.size(),
            "executed actions size");
  MTP_CHECK(e.terminated.size() == t && e.truncated.size() == t && e.success.size() == t,
            "flag sizes");
  MTP_CHECK(e.actor_states.size() == info.actor_names.size(), "actor count");
  MTP_CHECK(e.robot_states.size() == t1 * 31, "robot states size");
  MTP_CHECK(e.qpos.size() == t1 * 9 && e.qvel.size() == t1 * 9 && e.tcp_pose.size() == t1 * 7,
            "agent state sizes");
  MTP_CHECK(e.goal_pos.empty() || e.goal_pos.size() == t1 * 3, "goal size");
  MTP_CHECK(e.rgb.empty() || e.rgb.size() == t1 * info.height * info.width * 3, "rgb size");

  H5Id traj = MakeGroup(impl_->file.get(), "traj_" + std::to_string(e.episode_id));
  const hid_t g = traj.get();
  const hid_t bt = impl_->bool_type.get();
  WriteArray(g, "actions", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {t, hsize_t(e.action_dim)},
             e.actions.data());
  if (!e.executed_actions.empty())
    WriteArray(g, "executed_actions", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {t, hsize_t(e.action_dim)},
               e.executed_actions.data());
  WriteArray(g, "terminated", bt, bt, {t}, e.terminated.data());
  WriteArray(g, "truncated", bt, bt, {t}, e.truncated.data());
  WriteArray(g, "success", bt, bt, {t}, e.success.data());
  {
    H5Id states = MakeGroup(g, "env_states");
    H5Id actors = MakeGroup(states.get(), "actors");
    for (size_t i = 0; i < info.actor_names.size(); ++i) {
      MTP_CHECK(e.actor_states[i].size() == t1 * 13, "actor state size");
      WriteArray(actors.get(), info.actor_names[i], H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {t1, 13},
                 e.actor_states[i].data());
    }
    H5Id arts = MakeGroup(states.get(), "articulations");
    WriteArray(arts.get(), "panda", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {t1, 31},
               e.robot_states.data());
  }
  {
    H5Id obs = MakeGroup(g, "obs");
    if (!e.rgb.empty()) {
      H5Id sensor = MakeGroup(obs.get(), "sensor_data");
      H5Id cam = MakeGroup(sensor.get(), "base_camera");
      WriteArray(cam.get(), "rgb", H5T_STD_U8LE, H5T_NATIVE_UINT8,
                 {t1, hsize_t(info.height), hsize_t(info.width), 3}, e.rgb.data(), 1);
    }
    H5Id agent = MakeGroup(obs.get(), "agent");
    WriteArray(agent.get(), "qpos", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {t1, 9}, e.qpos.data());
    WriteArray(agent.get(), "qvel", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {t1, 9}, e.qvel.data());
    H5Id extra = MakeGroup(obs.get(), "extra");
    WriteArray(extra.get(), "tcp_pose", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {t1, 7},
               e.tcp_pose.data());
    if (!e.goal_pos.empty())
      WriteArray(extra.get(), "goal_pos", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {t1, 3},
                 e.goal_pos.data());
  }
  // "Success at any step", the protocol's metric (RollBall's ball may roll on out of the goal
  // in the steps recorded after the first success).
  const bool success =
      std::any_of(e.success.begin(), e.success.end(), [](auto v) { return v != 0; });
  impl_->episodes.push_back({{"episode_id", e.episode_id},
                             {"episode_seed", e.seed},
                             {"reset_kwargs", {{"seed", e.seed}}},
                             {"control_mode", info.control_mode},
                             {"elapsed_steps", e.num_steps},
                             {"success", success},
                             {"info", nlohmann::json::object()}});
}

std::string DatasetWriter::Finish(const nlohmann::json& extra) {
  const DatasetInfo& info = impl_->info;
  if (H5Fflush(impl_->file.get(), H5F_SCOPE_GLOBAL) < 0)
    throw SystemError(Msg("HDF5: cannot flush '", impl_->h5_tmp, "'"));
  impl_->file.Reset();
  nlohmann::json j;
  j["env_info"] = {{"env_id", info.env_id},
                   {"max_episode_steps", info.max_episode_steps},
                   {"env_kwargs",
                    {{"obs_mode", "rgb"},
                     {"control_mode", info.control_mode},
                     {"sim_backend", "bullet"},
                     {"render_mode", "rgb_array"},
                     {"sensor_configs", {{"width", info.width}, {"height", info.height}}}}}};
  j["episodes"] = impl_->episodes;
  // Every dataset names the world its episodes were made in (read back into DatasetInfo::world).
  j["physics_yaml"] = ToYamlText(info.world);
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  {
    std::ofstream out(impl_->json_tmp);
    if (!out)
      throw SystemError(Msg("cannot write '", impl_->json_tmp, "': ", std::strerror(errno)));
    out << j.dump(2) << "\n";
    if (!out)
      throw SystemError(Msg("cannot write '", impl_->json_tmp, "': ", std::strerror(errno)));
  }
  // The .h5 lands first: a reader opening the .h5 requires the JSON, and a JSON without its
  // .h5 cannot be mistaken for a dataset.
  std::error_code ec;
  fs::rename(impl_->h5_tmp, impl_->h5_path, ec);
  if (ec) throw SystemError(Msg("cannot rename to '", impl_->h5_path, "': ", ec.message()));
  fs::rename(impl_->json_tmp, impl_->json_path, ec);
  if (ec) throw SystemError(Msg("cannot rename to '", impl_->json_path, "': ", ec.message()));
  impl_->finished = true;
  return impl_->h5_path;
}

// ---- Reader ---------------------------------------------------------------------------------

namespace {

struct Reader {
  std::string path;
  H5Id file;

  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(Msg("dataset '", path, "': ", what));
  }

  bool Exists(hid_t parent, const std::string& name) const {
    // H5Lexists on a multi-component path fails if an intermediate is missing; walk it.
    std::string prefix;
    size_t start = 0;
    while (true) {
      const size_t slash = name.find('/', start);
      prefix = name.substr(0, slash);
      if (H5Lexists(parent, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
      if (slash == std::string::npos) return true;
      start = slash + 1;
    }
  }

  // Opens `name` under `parent`, checks its rank and the dims given (-1 = any), and returns
  // the dims.
  std::vector<hsize_t> Shape(hid_t parent, const std::string& where, const std::string& name,
                             const std::vector<long>& expect, H5Id* ds_out) const {
    if (!Exists(parent, name)) Fail(Msg("missing dataset '", where, "/", name, "'"));
    H5Id ds(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) Fail(Msg("cannot open dataset '", where, "/", name, "' (corrupt file?)"));
    H5Id space(H5Dget_space(ds.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank != static_cast<int>(expect.size()))
      Fail(Msg("'", where, "/", name, "' has rank ", rank, ", expected ", expect.size()));
    std::vector<hsize_t> dims(rank);
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    for (int i = 0; i < rank; ++i) {
      if (expect[i] >= 0 && dims[i] != static_cast<hsize_t>(expect[i])) {
        std::string got, want;
        for (int k = 0; k < rank; ++k) {
          got += (k ? ", " : "") + std::to_string(dims[k]);
          want += (k ? ", " : "") + (expect[k] < 0 ? std::string("*") : std::to_string(expect[k]));
        }
        Fail(Msg("'", where, "/", name, "' has shape [", got, "], expected [", want, "]"));
      }
    }
    *ds_out = std::move(ds);
    return dims;
  }

  template <typename T>
  void Read(const H5Id& ds, hid_t mem_type, std::vector<T>* out, size_t count,
            const std::string& what) const {
    out->resize(count);
    if (count > 0 && H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out->data()) < 0)
      Fail(Msg("cannot read '", what, "' (truncated or corrupt file, or wrong type)"));
  }
};

int ActionDim(const std::string& mode) { return sim::MakeController(mode)->action_dim(); }

// The JSON beside the file: the task, control mode, sizes and world (into d->info), checked
// against `options`; returns the metadata and the task.
std::unique_ptr<Task> ReadMetadata(const Reader& r, const std::string& h5_path,
                                   const ReadOptions& options, nlohmann::json* meta, Dataset* d) {
  const std::string json_path = DatasetJsonPath(h5_path);
  std::ifstream jin(json_path);
  if (!jin) r.Fail(Msg("metadata file '", json_path, "' is missing"));
  try {
    jin >> *meta;
  } catch (const std::exception& e) {
    r.Fail(Msg("metadata '", json_path, "' is not valid JSON"));
  }
  DatasetInfo& info = d->info;
  try {
    const auto& env_info = meta->at("env_info");
    info.env_id = env_info.at("env_id").get<std::string>();
    info.max_episode_steps = env_info.at("max_episode_steps").get<int>();
    info.control_mode = env_info.at("env_kwargs").at("control_mode").get<std::string>();
    meta->at("episodes").get<nlohmann::json::array_t>();
  } catch (const std::exception& e) {
    r.Fail(Msg("metadata '", json_path,
               "' lacks env_info.env_id / max_episode_steps / "
               "env_kwargs.control_mode or episodes"));
  }
  info.world = sim::StoredWorldDefaults();
  if (meta->contains("physics_yaml")) {
    if (!(*meta)["physics_yaml"].is_string())
      r.Fail(Msg("metadata '", json_path, "': physics_yaml must be a YAML string"));
    info.world = sim::ReadStoredWorld((*meta)["physics_yaml"].get<std::string>(),
                                      Msg("metadata '", json_path, "' physics_yaml"));
  }
  info.task = info.env_id;
  if (info.task.size() > 3 && info.task.compare(info.task.size() - 3, 3, "-v1") == 0)
    info.task.resize(info.task.size() - 3);
  if (!options.expect_task.empty() && info.task != options.expect_task)
    r.Fail(Msg("is a dataset of task '", info.task, "', expected '", options.expect_task, "'"));
  if (!options.expect_control_mode.empty() && info.control_mode != options.expect_control_mode)
    r.Fail(Msg("was recorded with control mode '", info.control_mode, "', expected '",
               options.expect_control_mode, "'"));
  std::unique_ptr<Task> task;
  try {
    task = MakeTask(info.task);
    info.action_dim = ActionDim(info.control_mode);
  } catch (const InputError& e) {
    r.Fail(e.what());
  }
  info.state_dim = 9 + 9 + 7 + (task->goal_in_observation() ? 3 : 0);
  return task;
}

// Agent state of group `gname` (T + 1 rows): qpos, qvel, tcp_pose (, goal_pos) side by side.
void ReadAgentState(const Reader& r, const H5Id& g, const std::string& gname, long t,
                    const DatasetInfo& info, EpisodeData* e) {
  struct Part {
    const char* name;
    int dim;
  };
  std::vector<Part> parts = {
      {"obs/agent/qpos", 9}, {"obs/agent/qvel", 9}, {"obs/extra/tcp_pose", 7}};
  if (info.state_dim == 28) parts.push_back({"obs/extra/goal_pos", 3});
  e->state.assign((t + 1) * info.state_dim, 0.f);
  int col = 0;
  H5Id ds;
  for (const auto& p : parts) {
    r.Shape(g.get(), gname, p.name, {t + 1, p.dim}, &ds);
    std::vector<float> buf;
    r.Read(ds, H5T_NATIVE_FLOAT, &buf, (t + 1) * p.dim, gname + "/" + p.name);
    for (long i = 0; i <= t; ++i)
      for (int c = 0; c < p.dim; ++c) e->state[i * info.state_dim + col + c] = buf[i * p.dim + c];
    col += p.dim;
  }
}

// World states of group `gname`: every actor (13 values each, in the task's world order, which
// the first call takes from the task into `info`) then the Panda (31).
void ReadEnvStates(const Reader& r, const H5Id& g, const std::string& gname, long t, Task& task,
                   DatasetInfo* info, EpisodeData* e) {
  const std::string actors_path = gname + "/env_states/actors";
  if (!r.Exists(r.file.get(), actors_path)) r.Fail(Msg("missing group '", actors_path, "'"));
  H5Id ag(H5Gopen2(r.file.get(), actors_path.c_str(), H5P_DEFAULT), H5Gclose);
  // Actor order: the task's world order (the JSON does not record it; the task does).
  if (info->actor_names.empty()) {
    sim::World probe_world;
    task.Load(probe_world);
    for (int a = 0; a < probe_world.num_actors(); ++a)
      info->actor_names.push_back(probe_world.actor_name(a));
    info->env_state_dim = 13 * static_cast<int>(info->actor_names.size()) + 31;
  }
  const int sd = info->env_state_dim;
  e->env_states.assign((t + 1) * sd, 0.0);
  int off = 0;
  std::vector<double> buf;
  H5Id ds;
  for (const auto& name : info->actor_names) {
    r.Shape(ag.get(), actors_path, name, {t + 1, 13}, &ds);
    r.Read(ds, H5T_NATIVE_DOUBLE, &buf, (t + 1) * 13, actors_path + "/" + name);
    for (long i = 0; i <= t; ++i)
      for (int c = 0; c < 13; ++c) e->env_states[i * sd + off + c] = buf[i * 13 + c];
    off += 13;
  }
  r.Shape(g.get(), gname, "env_states/articulations/panda", {t + 1, 31}, &ds);
  r.Read(ds, H5T_NATIVE_DOUBLE, &buf, (t + 1) * 31, gname + "/env_states/articulations/panda");
  for (long i = 0; i <= t; ++i)
    for (int c = 0; c < 31; ++c) e->env_states[i * sd + off + c] = buf[i * 31 + c];
}

// Episode `k` of the metadata, from its group traj_<episode_id>.
EpisodeData ReadEpisode(const Reader& r, const nlohmann::json& entry, size_t k,
                        const ReadOptions& options, Task& task, hid_t bool_type,
                        DatasetInfo* info) {
  EpisodeData e;
  try {
    e.episode_id = entry.at("episode_id").get<int>();
    e.seed = entry.at("episode_seed").get<std::uint64_t>();
    e.success = entry.value("success", false);
  } catch (const std::exception&) {
    r.Fail(Msg("metadata episode ", k, " lacks episode_id / episode_seed"));
  }
  const std::string gname = "traj_" + std::to_string(e.episode_id);
  if (!r.Exists(r.file.get(), gname)) r.Fail(Msg("missing group '", gname, "'"));
  H5Id g(H5Gopen2(r.file.get(), gname.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) r.Fail(Msg("cannot open group '", gname, "' (corrupt file?)"));
  H5Id ds;
  auto dims = r.Shape(g.get(), gname, "actions", {-1, info->action_dim}, &ds);
  const long t = static_cast<long>(dims[0]);
  e.num_steps = static_cast<int>(t);
  r.Read(ds, H5T_NATIVE_FLOAT, &e.actions, t * info->action_dim, gname + "/actions");
  if (r.Exists(g.get(), "executed_actions")) {
    r.Shape(g.get(), gname, "executed_actions", {t, info->action_dim}, &ds);
    r.Read(ds, H5T_NATIVE_FLOAT, &e.executed_actions, t * info->action_dim,
           gname + "/executed_actions");
  }
  r.Shape(g.get(), gname, "success", {t}, &ds);
  std::vector<std::uint8_t> flags;
  r.Read(ds, bool_type, &flags, t, gname + "/success");
  e.success_flags.assign(flags.begin(), flags.end());
  for (const char* name : {"terminated", "truncated"}) r.Shape(g.get(), gname, name, {t}, &ds);
  ReadAgentState(r, g, gname, t, *info, &e);
  if (options.load_rgb) {
    dims = r.Shape(g.get(), gname, "obs/sensor_data/base_camera/rgb", {t + 1, -1, -1, 3}, &ds);
    if (k == 0) {
      info->height = static_cast<int>(dims[1]);
      info->width = static_cast<int>(dims[2]);
    } else if (dims[1] != static_cast<hsize_t>(info->height) ||
               dims[2] != static_cast<hsize_t>(info->width)) {
      r.Fail(Msg("'", gname, "' images are ", dims[2], "x", dims[1], ", earlier ones ", info->width,
                 "x", info->height));
    }
    r.Read(ds, H5T_NATIVE_UINT8, &e.rgb, (t + 1) * dims[1] * dims[2] * 3,
           gname + "/obs/sensor_data/base_camera/rgb");
  }
  if (options.load_env_states) ReadEnvStates(r, g, gname, t, task, info, &e);
  return e;
}

}  // namespace

Dataset ReadDataset(const std::string& h5_path, const ReadOptions& options) {
  SilenceHdf5();
  Reader r;
  r.path = h5_path;
  std::error_code ec;
  if (!fs::exists(h5_path, ec)) throw InputError(Msg("dataset '", h5_path, "': no such file"));
  if (H5Fis_hdf5(h5_path.c_str()) <= 0) r.Fail("not an HDF5 file (truncated or corrupt)");
  r.file = H5Id(H5Fopen(h5_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!r.file.ok()) r.Fail("cannot open as HDF5 (truncated or corrupt)");
  Dataset d;
  d.path = h5_path;
  nlohmann::json meta;
  const std::unique_ptr<Task> task = ReadMetadata(r, h5_path, options, &meta, &d);
  H5Id bool_type = BoolType();
  const auto& episodes = meta["episodes"];
  for (size_t k = 0; k < episodes.size(); ++k) {
    if (options.max_episodes >= 0 && static_cast<int>(k) >= options.max_episodes) break;
    d.episodes.push_back(ReadEpisode(r, episodes[k], k, options, *task, bool_type.get(), &d.info));
  }
  return d;
}

}  // namespace mtp::tasks
