"""Bring a policy of your own and evaluate it as `mtpbench eval` would: the same env seeds, the
same visual conditions, the same episode length, the same success flags.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/evaluate_own_policy.py \
        --task PushCube --episodes 20 --conditions clean,red_light

The policy here is a stand-in (it moves the gripper towards a fixed point in front of the robot
with a little seeded noise); replace `OwnPolicy.__call__` with yours: it receives the
observation dict ("rgb" 128x128x3 uint8, "state" float32, and the state's parts) and returns an
action in env.action_space (4 numbers in [-1, 1] for pd_ee_delta_pos: dx, dy, dz, gripper).
The printout pairs each condition's episodes with the clean ones of the same env seed, as the
suites' vision check does: a policy whose outcomes never change with the image does not see.
"""
import argparse

import numpy as np

import mtpbench


class OwnPolicy:
    """A proportional move of the TCP towards `target` (metres, robot base frame), plus noise."""

    def __init__(self, seed, target=(0.05, 0.0, 0.05), gain=10.0, noise=0.1):
        self.seed = seed
        self.target = np.asarray(target, np.float32)
        self.gain = gain
        self.noise = noise
        self.rng = None

    def reset(self):
        # Called at every episode start: the same seed gives every episode the same noise.
        self.rng = np.random.default_rng(self.seed)

    def __call__(self, obs):
        tcp = obs["tcp_pose"][:3]
        move = np.clip(self.gain * (self.target - tcp), -1.0, 1.0)
        action = np.concatenate([move, [1.0]]).astype(np.float32)  # gripper open
        action[:3] += self.noise * self.rng.standard_normal(3).astype(np.float32)
        return np.clip(action, -1.0, 1.0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="PushCube", choices=mtpbench.task_names())
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--conditions", default="clean,red_light",
                        help="comma-separated, of " + ",".join(mtpbench.condition_names()))
    parser.add_argument("--seed", type=int, default=42, help="the policy's noise seed")
    args = parser.parse_args()
    conditions = args.conditions.split(",")
    if "clean" not in conditions:
        conditions.insert(0, "clean")
    results = {}
    for condition in conditions:
        results[condition] = mtpbench.evaluate(OwnPolicy(args.seed), args.task,
                                               condition=condition, episodes=args.episodes)
    clean = [e["success_once"] for e in results["clean"]["episodes"]]
    print("| condition | success | outcomes that differ from clean (same env seed) |")
    print("|---|---|---|")
    for condition, r in results.items():
        outcomes = [e["success_once"] for e in r["episodes"]]
        differ = sum(a != b for a, b in zip(outcomes, clean))
        print(f"| {condition} | {r['successes']}/{args.episodes} | {differ} |")


if __name__ == "__main__":
    main()
