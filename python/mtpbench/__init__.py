"""mtpbench from Python: the benchmark's task environments in Gymnasium's shape.

    import numpy as np
    import mtpbench

    env = mtpbench.make("PushCube", obs_mode="rgb", condition="green_light")
    obs, info = env.reset(seed=3)           # the episode `mtpbench env --task PushCube --seed 3` runs
    while True:
        action = np.zeros(env.action_space.shape, np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()

Observations are a dict of numpy arrays: "rgb" (128 x 128 x 3 uint8, the policy camera under the
env's condition; obs_mode "rgb" only), "state" (the agent state the policies read: qpos, qvel,
TCP pose and, for tasks that have one, the goal; float32), and its parts "qpos", "qvel",
"tcp_pose" (, "goal_pos"). The reward is the task's dense reward normalised to [0, 1] (the raw
one is info["dense_reward"]); `terminated` is success, `truncated` the task's step limit.
Gymnasium is not a dependency: the spaces are small classes of their own with Gymnasium's
attributes (shape, dtype, low, high, contains, sample).
"""
import json

import numpy as np

from . import _core

__all__ = ["Box", "Dict", "Env", "VectorEnv", "evaluate", "make", "task_names",
           "condition_names", "read_dataset", "optical_flow", "flow_methods"]


def task_names():
    """The registered task names (PushCube, PokeCube, PullCube, LiftPegUpright, RollBall)."""
    return list(_core.task_names())


def condition_names():
    """The visual conditions ("clean", the lights, saturation jitter, distractors, no_image)."""
    return list(_core.condition_names())


def flow_methods():
    """The optical-flow estimators ("tvl1" OpenCV's TV-L1, "fast" ours, "dis", "farneback")."""
    return list(_core.flow_methods())


def optical_flow(prev, next, method="fast"):
    """The flow from image `prev` to image `next` by `method`, exactly as `mtpbench flow` and the
    policies compute it: an H x W x 2 float32 array (dx, dy) in pixels with
    prev(x, y) ~ next(x + dx, y + dy). Images: H x W x 3 uint8 RGB (an observation's "rgb"),
    H x W uint8 grey, or H x W float32 grey in [0, 255]; both of one size and type, else a
    ValueError naming the problem."""
    return _core.optical_flow(np.ascontiguousarray(prev), np.ascontiguousarray(next), method)


def read_dataset(path, max_episodes=None, load_rgb=True, load_env_states=False):
    """A demonstration dataset written by `mtpbench demos` (or by h5py in ManiSkill's layout),
    read and checked as training reads it. `path` is the .h5 file or the folder holding it.

    Returns {"info": {task, control_mode, env_id, action_dim, state_dim, height, width,
    max_episode_steps, actor_names}, "episodes": [...], "path"}; each episode is a dict with
    episode_id, seed, success, num_steps (T), "actions" [T, A] float32, "state" [T + 1, S]
    float32 (qpos, qvel, tcp_pose, goal_pos where the task has one: what the policies read),
    "success_flags" [T] bool, "rgb" [T + 1, H, W, 3] uint8 (with load_rgb), "env_states"
    [T + 1, E] float64 (with load_env_states), and "executed_actions" for datasets made with
    action noise (the labels are then the expert's corrections)."""
    import glob
    import os
    if os.path.isdir(path):
        found = sorted(glob.glob(os.path.join(path, "trajectory*.h5")))
        if len(found) != 1:
            raise ValueError(f"dataset folder '{path}' holds {len(found)} trajectory*.h5 files, "
                             "expected one")
        path = found[0]
    return _core.read_dataset(path, -1 if max_episodes is None else int(max_episodes),
                              bool(load_rgb), bool(load_env_states))


class Box:
    """A box in R^n, as gymnasium.spaces.Box describes one."""

    def __init__(self, low, high, shape, dtype):
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)
        self.low = np.full(self.shape, low, self.dtype)
        self.high = np.full(self.shape, high, self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return (x.shape == self.shape and np.can_cast(x.dtype, self.dtype)
                and bool(np.all(x >= self.low)) and bool(np.all(x <= self.high)))

    def sample(self, rng):
        """A uniform sample (integer boxes: integers); `rng` is a numpy Generator."""
        low = np.where(np.isfinite(self.low), self.low, -1.0)
        high = np.where(np.isfinite(self.high), self.high, 1.0)
        if np.issubdtype(self.dtype, np.integer):
            return rng.integers(low, high, self.shape, endpoint=True).astype(self.dtype)
        return rng.uniform(low, high, self.shape).astype(self.dtype)

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


class Dict:
    """A dict of spaces, as gymnasium.spaces.Dict."""

    def __init__(self, spaces):
        self.spaces = dict(spaces)

    def __getitem__(self, key):
        return self.spaces[key]

    def keys(self):
        return self.spaces.keys()

    def contains(self, x):
        return (isinstance(x, dict) and x.keys() == self.spaces.keys()
                and all(s.contains(x[k]) for k, s in self.spaces.items()))

    def sample(self, rng):
        return {k: s.sample(rng) for k, s in self.spaces.items()}

    def __repr__(self):
        return "Dict(" + ", ".join(f"{k}: {s}" for k, s in self.spaces.items()) + ")"


class Env:
    """One task environment (tasks::Env in C++), stepped at 20 Hz."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, task, obs_mode="rgb", control_mode=None, condition="clean", world=None,
                 egl_device="auto"):
        self._env = _core.Env(task, obs_mode, control_mode or "", condition, world or "",
                              egl_device)
        self.task = task
        self.obs_mode = obs_mode
        self.condition = condition
        self.control_mode = self._env.control_mode
        self.max_episode_steps = self._env.max_episode_steps
        self.render_mode = "rgb_array"
        n = self._env.action_dim
        # Delta-position (and joint) modes take [-1, 1] per dimension; pd_joint_pos takes
        # joint angles (rad) and the gripper command.
        bound = np.inf if self.control_mode == "pd_joint_pos" else 1.0
        self.action_space = Box(-bound, bound, (n,), np.float32)
        parts = {"state": (self._env.state_dim,), "qpos": (9,), "qvel": (9,), "tcp_pose": (7,)}
        if self._env.state_dim == 28:
            parts["goal_pos"] = (3,)
        spaces = {k: Box(-np.inf, np.inf, shape, np.float32) for k, shape in parts.items()}
        if obs_mode == "rgb":
            spaces = {"rgb": Box(0, 255, (128, 128, 3), np.uint8), **spaces}
        self.observation_space = Dict(spaces)
        self._next_seed = 0
        self._episode = 0
        self._closed = False

    def reset(self, seed=None, options=None):
        """Starts an episode. `seed` is the env seed (the task's randomisation, the arm's reset
        noise, distractor poses); None continues from the last one (+1, from 0). `options`:
        {"episode": i} is the episode's index in an evaluation cell (the saturation jitter's
        factor is drawn per episode)."""
        self._check_open()
        if seed is None:
            seed = self._next_seed
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        self._next_seed = seed + 1
        self._episode = int((options or {}).get("episode", 0))
        obs = self._env.reset(int(seed), self._episode)
        return obs, {"seed": seed, "elapsed_steps": 0}

    def step(self, action):
        """One control step. A wrong shape or a non-finite value is a ValueError naming it."""
        self._check_open()
        obs, reward, success, truncated, flags, dense = self._env.step(np.asarray(action))
        info = json.loads(flags)
        info["dense_reward"] = dense
        info["elapsed_steps"] = self._env.elapsed_steps
        return obs, float(reward), bool(success), bool(truncated), info

    def render(self):
        """The task's human camera (rgb_array, H x W x 3 uint8) under the env's condition."""
        self._check_open()
        return self._env.render()

    def close(self):
        self._env = None
        self._closed = True

    def _check_open(self):
        if self._closed:
            raise RuntimeError("the env is closed")


class VectorEnv:
    """`num_envs` environments of one task stepped in lockstep, as Gymnasium's SyncVectorEnv
    (0.29) steps them: observations, rewards and flags stacked along a first axis of num_envs;
    an environment whose episode ends is reset in the same step (autoreset): the returned
    observation is its new episode's first, the last one is in info["final_observation"][i]
    and its info in info["final_info"][i].

    Seeds: reset(seed=s) starts environment i on env seed s + i (a list gives each its own);
    an autoreset draws that environment's next seed, its last + num_envs, so no two episodes
    of one run share a seed and a run is the same every time."""

    def __init__(self, num_envs, task, obs_mode="rgb", control_mode=None, condition="clean",
                 world=None, egl_device="auto"):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.envs = [Env(task, obs_mode, control_mode, condition, world, egl_device)
                     for _ in range(num_envs)]
        self.num_envs = num_envs
        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        a = self.single_action_space
        self.action_space = Box(a.low.flat[0], a.high.flat[0], (num_envs, *a.shape), a.dtype)
        self.observation_space = Dict({
            k: Box(s.low.flat[0], s.high.flat[0], (num_envs, *s.shape), s.dtype)
            for k, s in self.single_observation_space.spaces.items()})
        self._seeds = [0] * num_envs

    def reset(self, seed=None, options=None):
        if seed is None:
            seeds = [s + self.num_envs for s in self._seeds]
        elif isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"seed: {len(seed)} seeds for {self.num_envs} envs")
            seeds = list(seed)
        else:
            seeds = [seed + i for i in range(self.num_envs)]
        obs = []
        for i, (env, s) in enumerate(zip(self.envs, seeds)):
            obs.append(env.reset(seed=s, options=options)[0])
            self._seeds[i] = s
        return _stack(obs), {"seed": np.array(seeds)}

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions have shape {actions.shape}, "
                             f"expected {self.action_space.shape}")
        obs, rewards, terms, truncs = [], [], [], []
        final_obs = [None] * self.num_envs
        final_info = [None] * self.num_envs
        for i, env in enumerate(self.envs):
            o, r, term, trunc, info = env.step(actions[i])
            if term or trunc:
                final_obs[i], final_info[i] = o, info
                self._seeds[i] += self.num_envs
                o = env.reset(seed=self._seeds[i])[0]
            obs.append(o)
            rewards.append(r)
            terms.append(term)
            truncs.append(trunc)
        info = {"final_observation": np.array(final_obs, dtype=object),
                "final_info": np.array(final_info, dtype=object),
                "_final_observation": np.array([f is not None for f in final_obs])}
        return (_stack(obs), np.array(rewards), np.array(terms), np.array(truncs), info)

    def close(self):
        for env in self.envs:
            env.close()


def evaluate(policy_fn, task, condition="clean", episodes=50, first_env_seed=10000,
             episode_steps=0, obs_mode="rgb", control_mode=None, world=None, egl_device="auto"):
    """Rolls `policy_fn` out as an evaluation cell of `mtpbench eval` / a suite does: episode i
    on env seed first_env_seed + i (demonstrations use seeds below 10000), every episode run for
    episode_steps control steps (0: twice the task's limit, the suite default) whether or not it
    succeeds. `policy_fn(obs) -> action` is called once per step with the observation dict; if it
    has a `reset()` method, that is called at the start of every episode.

    Returns {"successes", "success_rate", "episodes": [{index, env_seed, success_once,
    first_success_step, success_at_end, normalized_return, steps}]}, the fields of a record's
    episodes (success_once: success at any step; normalized_return: the mean normalised reward
    over the steps)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if first_env_seed < 0:
        raise ValueError(f"first_env_seed must be >= 0, got {first_env_seed}")
    env = Env(task, obs_mode, control_mode, condition, world, egl_device)
    steps = episode_steps if episode_steps > 0 else 2 * env.max_episode_steps
    out = []
    for i in range(episodes):
        obs, _ = env.reset(seed=first_env_seed + i, options={"episode": i})
        if hasattr(policy_fn, "reset"):
            policy_fn.reset()
        e = {"index": i, "env_seed": first_env_seed + i, "success_once": False,
             "first_success_step": -1, "success_at_end": False, "normalized_return": 0.0,
             "steps": steps}
        for t in range(steps):
            obs, reward, success, _, _ = env.step(policy_fn(obs))
            e["normalized_return"] += reward
            if success and not e["success_once"]:
                e["success_once"], e["first_success_step"] = True, t + 1
            e["success_at_end"] = success
        e["normalized_return"] /= steps
        out.append(e)
    env.close()
    successes = sum(e["success_once"] for e in out)
    return {"successes": successes, "success_rate": successes / episodes, "episodes": out}


def _stack(observations):
    return {k: np.stack([o[k] for o in observations]) for k in observations[0]}


def make(task, obs_mode="rgb", control_mode=None, num_envs=1, condition="clean", world=None,
         egl_device="auto"):
    """An environment of `task` ("PushCube", ...); with num_envs > 1 a VectorEnv of them.
    obs_mode "rgb" (policy camera + state) or "state" (no renderer); control_mode None = the
    task's default (pd_ee_delta_pos); condition one of condition_names(); world a WorldConfig
    YAML file (default: the default world)."""
    if num_envs != 1:
        return VectorEnv(num_envs, task, obs_mode, control_mode, condition, world, egl_device)
    return Env(task, obs_mode, control_mode, condition, world, egl_device)
