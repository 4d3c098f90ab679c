"""Datasets and optical flow from Python, against the other readers and the CLI.

- `mtpbench.read_dataset` of a `mtpbench demos` folder gives what h5py reads under ManiSkill's
  keys (actions, rgb, the agent state as qpos + qvel + tcp_pose), and refuses a corrupt file
  with a ValueError naming it;
- `mtpbench.optical_flow` recovers a known shift, equals `mtpbench flow` bit for bit on the
  same two frames, and refuses mismatched images and unknown methods with a ValueError.

Run by ctest (tests/CMakeLists.txt) with MTPBENCH = the built binary.
"""
import subprocess

import h5py
import numpy as np
import pytest

import mtpbench

from conftest import BIN, H5, make_demos


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return make_demos(tmp_path_factory, "PullCube")


def test_read_dataset_gives_what_h5py_reads(demos):
    d = mtpbench.read_dataset(str(demos), load_env_states=True)
    info = d["info"]
    assert info["task"] == "PullCube" and info["env_id"] == "PullCube-v1"
    assert info["state_dim"] == 28 and info["action_dim"] == 4  # PullCube's state has the goal
    assert len(d["episodes"]) == 2
    with h5py.File(demos / H5, "r") as f:
        for e in d["episodes"]:
            g = f[f"traj_{e['episode_id']}"]
            t = e["num_steps"]
            np.testing.assert_array_equal(e["actions"], g["actions"][...])
            np.testing.assert_array_equal(e["rgb"], g["obs/sensor_data/base_camera/rgb"][...])
            state = np.concatenate([g["obs/agent/qpos"][...], g["obs/agent/qvel"][...],
                                    g["obs/extra/tcp_pose"][...], g["obs/extra/goal_pos"][...]],
                                   axis=1)
            np.testing.assert_array_equal(e["state"], state)
            assert e["state"].shape == (t + 1, 28) and e["state"].dtype == np.float32
            np.testing.assert_array_equal(e["success_flags"], g["success"][...])
            assert e["env_states"].shape[0] == t + 1 and e["env_states"].dtype == np.float64
    few = mtpbench.read_dataset(str(demos / H5), max_episodes=1, load_rgb=False)
    assert len(few["episodes"]) == 1 and "rgb" not in few["episodes"][0]


def test_read_dataset_refuses_a_corrupt_file(demos, tmp_path):
    bad = tmp_path / H5
    data = (demos / H5).read_bytes()
    bad.write_bytes(data[: len(data) // 3])
    (tmp_path / H5).with_suffix(".json").write_bytes((demos / H5).with_suffix(".json").read_bytes())
    with pytest.raises(ValueError, match=str(bad)):
        mtpbench.read_dataset(str(bad))


def textured(size, seed):
    rng = np.random.default_rng(seed)
    base = rng.uniform(0, 255, (size // 4, size // 4, 3))
    img = np.kron(base, np.ones((4, 4, 1)))  # blocks of 4 px: texture a flow can follow
    return np.clip(img, 0, 255).astype(np.uint8)


def test_optical_flow_recovers_a_shift():
    a = textured(64, 0)
    b = np.roll(a, 2, axis=1)  # content moves 2 px right: flow (2, 0)
    for method in mtpbench.flow_methods():
        f = mtpbench.optical_flow(a, b, method)
        assert f.shape == (64, 64, 2) and f.dtype == np.float32
        inner = f[8:-8, 8:-8]
        assert abs(np.median(inner[..., 0]) - 2.0) < 0.25, method
        assert abs(np.median(inner[..., 1])) < 0.25, method


def read_flo(path):
    with open(path, "rb") as f:
        assert np.fromfile(f, np.float32, 1)[0] == np.float32(202021.25)
        w, h = np.fromfile(f, np.int32, 2)
        return np.fromfile(f, np.float32, w * h * 2).reshape(h, w, 2)


def test_optical_flow_equals_the_cli(tmp_path):
    env = mtpbench.make("PushCube", obs_mode="rgb")
    obs, _ = env.reset(seed=3)
    first = obs["rgb"]
    for _ in range(3):
        obs, *_ = env.step(np.array([0.5, 0.2, 0.0, 1.0], np.float32))
    env.close()
    for name, img in (("a", first), ("b", obs["rgb"])):  # binary PPM: RGB bytes as they are
        h, w, _ = img.shape
        (tmp_path / f"{name}.ppm").write_bytes(f"P6 {w} {h} 255\n".encode() + img.tobytes())
    for method in ("fast", "dis"):
        subprocess.run([BIN, "--log-level", "warn", "flow", "--method", method,
                        str(tmp_path / "a.ppm"), str(tmp_path / "b.ppm"), "--out",
                        str(tmp_path / f"{method}.flo")], check=True, stdin=subprocess.DEVNULL)
        np.testing.assert_array_equal(mtpbench.optical_flow(first, obs["rgb"], method),
                                      read_flo(tmp_path / f"{method}.flo"))


def test_optical_flow_refuses_bad_images_and_methods():
    a = textured(32, 1)
    with pytest.raises(ValueError, match="size"):
        mtpbench.optical_flow(a, textured(64, 1))
    with pytest.raises(ValueError, match="must be one of .*got 'raft'"):
        mtpbench.optical_flow(a, a, "raft")
    with pytest.raises(ValueError, match="H x W x 3 uint8"):
        mtpbench.optical_flow(a.astype(np.float64), a)
