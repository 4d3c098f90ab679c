// mtpbench._core: the task environments for Python (pybind11). One tasks::Env per object, with
// its own EGL renderer for obs_mode "rgb"; python/mtpbench/__init__.py gives it Gymnasium's
// shape (spaces, reset/step tuples). Observations are copied into numpy arrays. Also the
// dataset reader (tasks/dataset_reader.h) and the optical-flow estimators (flow/estimator.h).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "flow/estimator.h"
#include "sim/render/renderer.h"
#include "tasks/dataset_reader.h"
#include "tasks/env.h"
#include "tasks/registry.h"

namespace py = pybind11;

namespace mtp::python {
namespace {

py::array_t<float> ToArray(const Eigen::VectorXd& v) {
  py::array_t<float> a(v.size());
  auto m = a.mutable_unchecked<1>();
  for (Eigen::Index i = 0; i < v.size(); ++i) m(i) = static_cast<float>(v[i]);
  return a;
}

py::dict ObservationDict(const tasks::EnvObservation& o) {
  py::dict d;
  if (!o.rgb.empty()) {
    py::array_t<uint8_t> rgb({o.rgb.rows, o.rgb.cols, 3});
    std::memcpy(rgb.mutable_data(), o.rgb.data, static_cast<size_t>(o.rgb.total()) * 3);
    d["rgb"] = rgb;
  }
  d["state"] = ToArray(o.AgentState());
  d["qpos"] = ToArray(o.qpos);
  d["qvel"] = ToArray(o.qvel);
  d["tcp_pose"] = ToArray(o.tcp_pose);
  if (o.goal_pos.size() > 0) d["goal_pos"] = ToArray(o.goal_pos);
  return d;
}

// An environment of one task, as `mtpbench env --task` and the evaluation runner step it.
class PyEnv {
 public:
  PyEnv(const std::string& task, const std::string& obs_mode, const std::string& control_mode,
        const std::string& condition, const std::string& world, const std::string& egl_device) {
    if (obs_mode != "rgb" && obs_mode != "state")
      throw InputError(Msg("obs_mode must be 'rgb' or 'state', got '", obs_mode, "'"));
    tasks::EnvConfig c;
    c.task = task;
    c.control_mode = control_mode;
    c.condition = condition;
    if (!world.empty()) {
      ApplyYamlFile(world, &c.world);  // a WorldConfig YAML, as `demos --world` reads it
      c.world.Validate();
    }
    c.Validate();
    if (obs_mode == "rgb") {
      sim::RendererConfig rc;
      rc.device = egl_device;
      renderer_ = sim::Renderer::Create(rc);
    }
    env_ = std::make_unique<tasks::Env>(c, renderer_.get());
  }

  py::dict Reset(std::uint64_t seed, int episode) {
    return ObservationDict(env_->Reset(seed, episode));
  }

  // (obs, normalized reward, success, truncated, flags as JSON text, dense reward)
  py::tuple Step(const py::array_t<double, py::array::c_style | py::array::forcecast>& action) {
    if (action.ndim() != 1 || action.shape(0) != env_->action_dim())
      throw InputError(Msg("action has shape (", action.ndim() == 1 ? action.shape(0) : -1,
                           ",), expected (", env_->action_dim(), ",)"));
    Eigen::VectorXd a(env_->action_dim());
    for (int i = 0; i < a.size(); ++i) a[i] = action.at(i);
    const tasks::StepResult r = env_->Step(a);  // InputError naming a non-finite component
    return py::make_tuple(ObservationDict(r.obs), r.normalized_reward, r.success, r.truncated,
                          r.flags.ToJson().dump(), r.reward);
  }

  py::array_t<uint8_t> Render() {
    if (!renderer_) throw InputError("render() needs obs_mode='rgb' (an env with a renderer)");
    const cv::Mat rgb = env_->RenderCamera(env_->task().human_camera());
    py::array_t<uint8_t> out({rgb.rows, rgb.cols, 3});
    std::memcpy(out.mutable_data(), rgb.data, static_cast<size_t>(rgb.total()) * 3);
    return out;
  }

  int action_dim() const { return env_->action_dim(); }
  int state_dim() const { return static_cast<int>(env_->Observe(false).AgentState().size()); }
  int max_episode_steps() const { return env_->max_episode_steps(); }
  int elapsed_steps() const { return env_->elapsed_steps(); }
  std::string control_mode() const { return env_->control_mode(); }
  std::string task() const { return env_->task().name(); }

 private:
  std::unique_ptr<sim::Renderer> renderer_;  // declared first: outlives the env
  std::unique_ptr<tasks::Env> env_;
};

// A numpy array of `shape` holding a copy of `n` values from `data`.
template <typename T>
py::array_t<T> Copy(const T* data, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::memcpy(a.mutable_data(), data, static_cast<size_t>(a.size()) * sizeof(T));
  return a;
}

// A dataset as the C++ side reads it (tasks::ReadDataset: the same checks and errors): "info"
// (task, control mode, sizes, env id, actor names) and "episodes", each a dict of numpy arrays.
py::dict ReadDataset(const std::string& path, int max_episodes, bool load_rgb,
                     bool load_env_states) {
  tasks::ReadOptions options;
  options.max_episodes = max_episodes;
  options.load_rgb = load_rgb;
  options.load_env_states = load_env_states;
  const tasks::Dataset d = tasks::ReadDataset(path, options);
  const tasks::DatasetInfo& i = d.info;
  py::dict info;
  info["task"] = i.task;
  info["control_mode"] = i.control_mode;
  info["env_id"] = i.env_id;
  info["action_dim"] = i.action_dim;
  info["state_dim"] = i.state_dim;
  info["height"] = i.height;
  info["width"] = i.width;
  info["max_episode_steps"] = i.max_episode_steps;
  info["actor_names"] = i.actor_names;
  py::list episodes;
  for (const auto& e : d.episodes) {
    const py::ssize_t t = e.num_steps;
    py::dict ep;
    ep["episode_id"] = e.episode_id;
    ep["seed"] = e.seed;
    ep["success"] = e.success;
    ep["num_steps"] = e.num_steps;
    ep["actions"] = Copy(e.actions.data(), {t, i.action_dim});
    if (!e.executed_actions.empty())
      ep["executed_actions"] = Copy(e.executed_actions.data(), {t, i.action_dim});
    ep["state"] = Copy(e.state.data(), {t + 1, i.state_dim});
    py::array_t<bool> flags(t);
    for (py::ssize_t k = 0; k < t; ++k) flags.mutable_at(k) = e.success_flags[k];
    ep["success_flags"] = flags;
    if (!e.rgb.empty()) ep["rgb"] = Copy(e.rgb.data(), {t + 1, i.height, i.width, 3});
    if (!e.env_states.empty())
      ep["env_states"] = Copy(e.env_states.data(), {t + 1, i.env_state_dim});
    episodes.append(ep);
  }
  py::dict out;
  out["info"] = info;
  out["episodes"] = episodes;
  out["path"] = d.path;
  return out;
}

// An image for the flow estimators: H x W x 3 uint8 RGB, H x W uint8 grey, or H x W float32 grey
// in [0, 255] (a view, no copy: the array outlives the call).
cv::Mat FlowImage(const py::array& a, const char* which) {
  const bool u8 = a.dtype().is(py::dtype::of<uint8_t>());
  const bool f32 = a.dtype().is(py::dtype::of<float>());
  if (!(a.flags() & py::array::c_style))
    throw InputError(Msg(which, ": the array must be C-contiguous (np.ascontiguousarray)"));
  if (a.ndim() == 3 && a.shape(2) == 3 && u8)
    return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3,
                   const_cast<void*>(a.data()));
  if (a.ndim() == 2 && (u8 || f32))
    return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)),
                   u8 ? CV_8UC1 : CV_32FC1, const_cast<void*>(a.data()));
  throw InputError(Msg(which, ": expected an H x W x 3 uint8 RGB image or an H x W uint8 or ",
                       "float32 grey image, got ", a.ndim(), " dimensions of ",
                       std::string(py::str(a.dtype()))));
}

// The flow from `prev` to `next` (H x W x 2 float32, px) by `method`, as `mtpbench flow` computes
// it.
py::array_t<float> OpticalFlow(const py::array& prev, const py::array& next,
                               const std::string& method) {
  const cv::Mat a = FlowImage(prev, "prev"), b = FlowImage(next, "next");
  auto estimator = flow::MakeFlowEstimator(method);  // InputError for an unknown method
  cv::Mat f;
  {
    py::gil_scoped_release release;
    f = estimator->Compute(a, b);  // InputError for images of different size or type
  }
  if (!f.isContinuous()) f = f.clone();
  return Copy(f.ptr<float>(), {f.rows, f.cols, 2});
}

}  // namespace
}  // namespace mtp::python

PYBIND11_MODULE(_core, m) {
  using mtp::python::PyEnv;
  m.doc() = "mtpbench task environments (C++ core); use the mtpbench package";
  // Bad input is a ValueError (its message names the input), the outside world an OSError.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const mtp::InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const mtp::SystemError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });
  m.def("task_names", &mtp::tasks::TaskNames, "the registered task names");
  m.def("condition_names", &mtp::tasks::ConditionNames, "the visual conditions");
  m.def("flow_methods", &mtp::flow::FlowMethods, "the optical-flow estimators");
  m.def("read_dataset", &mtp::python::ReadDataset, py::arg("path"), py::arg("max_episodes"),
        py::arg("load_rgb"), py::arg("load_env_states"));
  m.def("optical_flow", &mtp::python::OpticalFlow, py::arg("prev"), py::arg("next"),
        py::arg("method"));
  py::class_<PyEnv>(m, "Env")
      .def(py::init<const std::string&, const std::string&, const std::string&, const std::string&,
                    const std::string&, const std::string&>(),
           py::arg("task"), py::arg("obs_mode"), py::arg("control_mode"), py::arg("condition"),
           py::arg("world"), py::arg("egl_device"))
      .def("reset", &PyEnv::Reset, py::arg("seed"), py::arg("episode") = 0)
      .def("step", &PyEnv::Step, py::arg("action"))
      .def("render", &PyEnv::Render)
      .def_property_readonly("action_dim", &PyEnv::action_dim)
      .def_property_readonly("state_dim", &PyEnv::state_dim)
      .def_property_readonly("max_episode_steps", &PyEnv::max_episode_steps)
      .def_property_readonly("elapsed_steps", &PyEnv::elapsed_steps)
      .def_property_readonly("control_mode", &PyEnv::control_mode)
      .def_property_readonly("task", &PyEnv::task);
}
