"""A policy trained elsewhere, benchmarked here: examples/python/train_torchscript_policy.py
trains a small policy in PyTorch on a tiny dataset written by `mtpbench demos`, exports it, and
`mtpbench eval` and `mtpbench suite` evaluate its spec as they evaluate a checkpoint.

- eval writes a record whose policy is "torchscript", fingerprinted by the spec and the module;
  the same seeds give the same episodes;
- a suite method with `checkpoint: SPEC.yaml` trains nothing, evaluates, and plans 0 cells when
  run again; a re-exported module is refused as "another checkpoint" until --force.

Run by ctest (tests/CMakeLists.txt) with MTPBENCH = the built binary.
"""
import json
import os
import subprocess
import sys

import pytest

from conftest import BIN, make_demos
ROOT = os.environ.get("MTP_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
EXAMPLE = os.path.join(ROOT, "examples", "python", "train_torchscript_policy.py")


def mtpbench(*args, check=True):
    return subprocess.run([BIN, "--log-level", "warn", *args], capture_output=True, text=True,
                          check=check, stdin=subprocess.DEVNULL, timeout=600)


def train(demos, out, seed):
    subprocess.run([sys.executable, EXAMPLE, "--demos", str(demos), "--out", str(out),
                    "--steps", "30", "--batch", "16", "--seed", str(seed)],
                   check=True, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("torchscript")
    demos = make_demos(tmp_path_factory, "PushCube")
    train(demos, tmp / "bc", seed=0)
    return tmp, demos


def test_the_export_writes_a_module_and_its_spec(exported):
    tmp, _ = exported
    spec = (tmp / "bc.yaml").read_text()
    assert "torchscript: \"bc.pt\"" in spec and "task: \"PushCube\"" in spec, spec
    assert (tmp / "bc.pt").stat().st_size > 0


def test_eval_rolls_the_spec_out_as_a_checkpoint(exported):
    tmp, _ = exported
    records = []
    for name in ("a", "b"):
        out = tmp / f"{name}.json"
        r = mtpbench("eval", "--checkpoint", str(tmp / "bc.yaml"), "--task", "PushCube",
                     "--seeds", "22", "--episodes", "2", "--episode-steps", "12", "--out", str(out),
                     "--no-progress")
        assert "PushCube torchscript clean seed 22: success" in r.stdout, r.stdout + r.stderr
        records.append(json.loads(out.read_text()))
    rec = records[0]
    assert rec["cell"]["policy"] == "torchscript"
    assert rec["checkpoint"]["hash"].count("fnv1a64:") == 2  # the spec's and the module's
    assert len(rec["episodes"]) == 2
    # Same spec, same seeds: the same episodes (their wall times aside).
    strip = [[{k: v for k, v in e.items() if k != "wall_seconds"} for e in r["episodes"]]
             for r in records]
    assert strip[0] == strip[1]


def test_eval_refuses_another_task_in_one_line(exported):
    tmp, _ = exported
    r = mtpbench("eval", "--checkpoint", str(tmp / "bc.yaml"), "--task", "PullCube",
                 "--episodes", "1", check=False)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "was trained on PushCube, not --task PullCube" in r.stderr, r.stderr


def test_a_suite_method_from_a_file_trains_nothing_and_resumes(exported):
    tmp, demos = exported
    suite = tmp / "own.yaml"
    suite.write_text("name: own\ntasks: [PushCube]\nmethods:\n"
                     "  - {name: bc, checkpoint: bc.yaml, label: BC (TorchScript)}\n"
                     "conditions: [clean, green_light]\nseeds: [22]\nepisodes: 2\n"
                     "episode_steps: 12\n")
    out, store = tmp / "results" / "own", tmp / "store"
    r = mtpbench("suite", str(suite), "--out", str(out), "--store", str(store), "--no-progress")
    records = sorted(p.name for p in (out / "records").iterdir())
    assert len(records) == 2, records
    assert not (store / "checkpoints").exists()  # nothing trained
    assert not (store / "demos").exists()  # and no demonstrations made
    table = (out / "tables.md").read_text()
    assert "BC (TorchScript)" in table, table
    plan = mtpbench("suite", str(suite), "--out", str(out), "--store", str(store), "--plan")
    assert "evaluate  0 of 2 cells" in plan.stdout + plan.stderr, plan.stdout + plan.stderr
    # A module exported again (another seed) is another policy: its records are not reused.
    train(demos, tmp / "bc", seed=1)
    r = mtpbench("suite", str(suite), "--out", str(out), "--store", str(store), check=False)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "it was made from another checkpoint" in r.stderr, r.stderr
    mtpbench("suite", str(suite), "--out", str(out), "--store", str(store), "--force",
             "--no-progress")
