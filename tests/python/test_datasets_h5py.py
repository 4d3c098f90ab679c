"""Our demonstration datasets in the field's tools, and theirs in ours (h5py, ManiSkill's layout).

- A dataset written by `mtpbench demos` opens in h5py under the key paths ManiSkill3's loaders
  read (`traj_<id>/actions`, `obs/agent/qpos`, `obs/sensor_data/base_camera/rgb`, `env_states`,
  `terminated`/`truncated`/`success`), with the dtypes and shapes ManiSkill writes, and its JSON
  sidecar names the episodes as ManiSkill's does.
- A file written by h5py in ManiSkill's own dtypes (float32 env states, as ManiSkill stores them;
  ours are float64) reads back in mtpbench: `replay` re-simulates it and reproduces every
  episode's success.

Run by ctest (tests/CMakeLists.txt) with MTPBENCH = the built binary.
"""
import json
import shutil
import subprocess

import h5py
import numpy as np
import pytest

from conftest import BIN, H5, make_demos


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return make_demos(tmp_path_factory, "PushCube")


def test_ours_opens_under_maniskills_keys(demos):
    meta = json.loads((demos / H5).with_suffix(".json").read_text())
    assert meta["env_info"]["env_id"] == "PushCube-v1"
    assert meta["env_info"]["env_kwargs"]["control_mode"] == "pd_ee_delta_pos"
    with h5py.File(demos / H5, "r") as f:
        assert sorted(f.keys()) == [f"traj_{e['episode_id']}" for e in meta["episodes"]]
        for e in meta["episodes"]:
            g = f[f"traj_{e['episode_id']}"]
            t = e["elapsed_steps"]
            assert g["actions"].shape == (t, 4) and g["actions"].dtype == np.float32
            for key, width in [("obs/agent/qpos", 9), ("obs/agent/qvel", 9),
                               ("obs/extra/tcp_pose", 7)]:
                assert g[key].shape == (t + 1, width) and g[key].dtype == np.float32, key
            rgb = g["obs/sensor_data/base_camera/rgb"]
            assert rgb.shape == (t + 1, 128, 128, 3) and rgb.dtype == np.uint8
            assert rgb[...].std() > 0  # a rendered scene, not a blank frame
            for key in ("terminated", "truncated", "success"):
                assert g[key].shape == (t,) and g[key].dtype == np.bool_, key
            assert bool(g["success"][-1]) == e["success"]
            assert g["env_states/articulations/panda"].shape == (t + 1, 31)
            for actor in g["env_states/actors"].values():
                assert actor.shape == (t + 1, 13)  # pose (7) + linear and angular velocity
            # The actions are the delta-position commands in [-1, 1] plus the gripper.
            assert np.all(np.abs(g["actions"][...]) <= 1.0)


def copy_as_maniskill(src, dst):
    """Rewrites `src` with h5py, every dataset in ManiSkill's dtypes (env states float32)."""
    with h5py.File(src, "r") as fin, h5py.File(dst, "w") as fout:
        def copy(name, obj):
            if isinstance(obj, h5py.Dataset):
                data = obj[...]
                if name.split("/")[1] == "env_states":
                    data = data.astype(np.float32)
                fout.create_dataset(name, data=data)
        fin.visititems(copy)


def test_a_file_written_by_h5py_in_maniskills_dtypes_replays(demos, tmp_path):
    out = tmp_path / "PushCube"
    out.mkdir()
    copy_as_maniskill(demos / H5, out / H5)
    shutil.copy((demos / H5).with_suffix(".json"), (out / H5).with_suffix(".json"))
    with h5py.File(out / H5, "r") as f:
        assert f["traj_0/env_states/articulations/panda"].dtype == np.float32
    r = subprocess.run([BIN, "replay", str(out / H5)], capture_output=True, text=True,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["episodes"] == 2 and summary["success_reproduced"] == 2
    # Our float64 file replays to 0.0 exactly. Rounding the first state to float32 (7 digits)
    # is a perturbation that contacts amplify: the largest deviation, over positions,
    # quaternions and velocities of every step, measured 0.136 (a velocity, at a contact).
    assert 0.0 < summary["max_state_deviation"] < 1.0


def test_a_file_that_is_not_a_dataset_is_refused_in_one_line(tmp_path):
    bad = tmp_path / H5
    with h5py.File(bad, "w") as f:
        f.create_dataset("traj_0/actions", data=np.zeros((3, 4), np.float32))
    (tmp_path / H5).with_suffix(".json").write_text("{}")
    r = subprocess.run([BIN, "replay", str(bad)], capture_output=True, text=True,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and str(bad) in r.stderr, r.stderr
