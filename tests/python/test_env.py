"""`import mtpbench`: the environments from Python behave as Gymnasium's env checker asks and
step exactly as the CLI does.

- spaces hold the observations reset and step return; the same seed gives the same rollout;
- a NaN or wrongly shaped action is a ValueError naming the action; a bad task names the known;
- one episode stepped from Python equals `mtpbench env --task --seed --actions --json`, bit for
  bit (float32 of the CLI's doubles).
Needs PYTHONPATH = the build's python/ folder and MTPBENCH = the binary (ctest sets both).
"""
import json
import os
import subprocess

import numpy as np
import pytest

import mtpbench

BIN = os.environ.get("MTPBENCH", "mtpbench")


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    frames = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        frames.append(obs)
    return frames


def test_spaces_hold_the_observations_and_seeds_repeat():
    env = mtpbench.make("PushCube", obs_mode="rgb")
    assert env.action_space.shape == (4,) and env.action_space.dtype == np.float32
    assert env.observation_space["rgb"].shape == (128, 128, 3)
    rng = np.random.default_rng(0)
    actions = [env.action_space.sample(rng) for _ in range(5)]
    a = rollout(env, 3, actions)
    for obs in a:
        assert env.observation_space.contains(obs), {k: (v.shape, v.dtype) for k, v in obs.items()}
    assert a[0]["rgb"].std() > 0  # a rendered scene
    b = rollout(env, 3, actions)
    for x, y in zip(a, b):
        for k in x:
            np.testing.assert_array_equal(x[k], y[k])
    c = rollout(env, 4, actions)
    assert not np.array_equal(a[0]["state"], c[0]["state"])  # another seed, another episode
    assert env.render().ndim == 3
    env.close()


def test_step_returns_gymnasiums_tuple_and_truncates_at_the_limit():
    env = mtpbench.make("PullCube", obs_mode="state")
    assert "rgb" not in env.observation_space.keys()
    obs, info = env.reset(seed=1)
    assert info["seed"] == 1
    for t in range(env.max_episode_steps):
        obs, reward, terminated, truncated, info = env.step(np.zeros(4, np.float32))
        assert 0.0 <= reward <= 1.0 and isinstance(terminated, bool)
        assert info["elapsed_steps"] == t + 1 and "success" in info
        assert truncated == (t + 1 == env.max_episode_steps)
    # reset(seed=None) continues from the last seed
    _, info = env.reset()
    assert info["seed"] == 2


def test_bad_input_is_a_value_error_naming_it():
    env = mtpbench.make("PushCube", obs_mode="state")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="nan|NaN|finite"):
        env.step(np.array([0.0, np.nan, 0.0, 1.0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="known tasks"):
        mtpbench.make("FlyCube")
    with pytest.raises(ValueError, match="condition"):
        mtpbench.make("PushCube", condition="purple_light")
    with pytest.raises(ValueError, match="obs_mode"):
        mtpbench.make("PushCube", obs_mode="depth")


def test_an_episode_from_python_equals_the_cli(tmp_path):
    rng = np.random.default_rng(7)
    actions = rng.uniform(-1, 1, (12, 4))
    path = tmp_path / "acts.csv"
    path.write_text("\n".join(",".join(repr(float(v)) for v in a) for a in actions) + "\n")
    out = subprocess.run([BIN, "env", "--task", "PushCube", "--seed", "5", "--actions", str(path),
                          "--json"], capture_output=True, text=True, check=True,
                         stdin=subprocess.DEVNULL).stdout
    lines = [json.loads(line) for line in out.splitlines()]
    assert len(lines) == 13
    env = mtpbench.make("PushCube", obs_mode="state")
    frames = rollout(env, 5, actions)
    for cli, py in zip(lines, frames):
        np.testing.assert_array_equal(np.float32(cli["qpos"]), py["qpos"])
        np.testing.assert_array_equal(np.float32(cli["tcp_pose"]), py["tcp_pose"])


def test_vector_envs_stack_seed_apart_and_autoreset():
    venv = mtpbench.make("PushCube", obs_mode="state", num_envs=3)
    assert venv.action_space.shape == (3, 4)
    obs, info = venv.reset(seed=10)
    assert obs["state"].shape == (3, 25) and list(info["seed"]) == [10, 11, 12]
    single = mtpbench.make("PushCube", obs_mode="state")
    for i in range(3):  # sub-env i runs env seed 10 + i, as a single env does
        np.testing.assert_array_equal(obs["state"][i], single.reset(seed=10 + i)[0]["state"])
    zeros = np.zeros((3, 4), np.float32)
    for _ in range(single.max_episode_steps - 1):
        obs, rewards, terms, truncs, info = venv.step(zeros)
        assert not truncs.any()
    obs, rewards, terms, truncs, info = venv.step(zeros)  # the step limit: all truncate
    assert truncs.all() and info["_final_observation"].all()
    for i in range(3):  # the returned observation is the next episode's (seed + num_envs)
        np.testing.assert_array_equal(obs["state"][i], single.reset(seed=13 + i)[0]["state"])
        assert info["final_observation"][i]["state"].shape == (25,)
        assert info["final_info"][i]["elapsed_steps"] == single.max_episode_steps
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 4)))


class StillWithGripperClosed:
    """A policy of one fixed action that counts the episodes it was reset for."""

    def __init__(self):
        self.resets = 0

    def reset(self):
        self.resets += 1

    def __call__(self, obs):
        return np.array([0.0, 0.0, 0.0, -1.0], np.float32)


def test_evaluate_runs_a_cell_of_the_cli_runner():
    policy = StillWithGripperClosed()
    a = mtpbench.evaluate(policy, "PushCube", episodes=3, episode_steps=4, obs_mode="state")
    assert policy.resets == 3
    assert [e["env_seed"] for e in a["episodes"]] == [10000, 10001, 10002]
    assert all(e["steps"] == 4 and 0.0 <= e["normalized_return"] <= 1.0 for e in a["episodes"])
    assert a["success_rate"] == a["successes"] / 3
    b = mtpbench.evaluate(policy, "PushCube", episodes=3, episode_steps=4, obs_mode="state")
    assert a == b  # deterministic
    with pytest.raises(ValueError, match="episodes"):
        mtpbench.evaluate(policy, "PushCube", episodes=0)
