"""Shared by the Python tests (pytest loads this file for every test in the folder): the built
mtpbench binary (MTPBENCH, set by ctest), the name of the file `mtpbench demos` writes, and a
helper that makes a small dataset with it."""
import os
import subprocess

BIN = os.environ.get("MTPBENCH", "mtpbench")
H5 = "trajectory.rgb.pd_ee_delta_pos.bullet.h5"


def make_demos(tmp_path_factory, task, episodes=2):
    """A folder of `episodes` demonstrations of `task` written by `mtpbench demos`."""
    out = tmp_path_factory.mktemp("demos") / task
    subprocess.run([BIN, "--log-level", "warn", "demos", "--task", task, "--episodes",
                    str(episodes), "--out", str(out)], check=True, stdin=subprocess.DEVNULL)
    return out
