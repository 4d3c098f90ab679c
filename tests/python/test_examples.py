"""The examples under examples/python run as their docstrings say (a short version of each), so
they cannot rot. Needs PYTHONPATH = the build's python/ folder (ctest sets it)."""
import os
import subprocess
import sys

ROOT = os.environ.get("MTP_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))


def run_example(name, *args):
    path = os.path.join(ROOT, "examples", "python", name)
    return subprocess.run([sys.executable, path, *args], capture_output=True, text=True,
                          check=True, timeout=600).stdout


def test_evaluate_own_policy_pairs_each_condition_with_clean():
    out = run_example("evaluate_own_policy.py", "--task", "PullCube", "--episodes", "2",
                      "--conditions", "no_image")
    rows = [line for line in out.splitlines() if line.startswith("| ") and "---" not in line]
    assert rows[0].startswith("| condition |"), out
    names = [r.split("|")[1].strip() for r in rows[1:]]
    assert names == ["clean", "no_image"], out
    clean = rows[1].split("|")
    assert clean[2].strip().endswith("/2") and clean[3].strip() == "0", out  # clean vs itself
