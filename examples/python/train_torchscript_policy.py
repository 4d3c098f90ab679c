"""Train a policy in PyTorch on one of our demonstration datasets, export it as TorchScript, and
benchmark it here like any trained policy.

    build/release/bench/mtpbench demos --task PushCube --episodes 50 --out runs/demos/PushCube
    /usr/bin/python3 examples/python/train_torchscript_policy.py \
        --demos runs/demos/PushCube --out runs/torchscript/pushcube_bc --steps 3000
    build/release/bench/mtpbench eval --checkpoint runs/torchscript/pushcube_bc.yaml \
        --task PushCube --episodes 50 --condition green_light

The script writes two files: OUT.pt (the module, torch.jit.script) and OUT.yaml (its spec: the
inputs forward() takes, the image size, the observation and action windows, the min-max
normalisation of state and actions). `mtpbench eval`, `mtpbench profile` and suites (a method
with `checkpoint: OUT.yaml`) read the spec wherever they read a checkpoint; records fingerprint
the spec and the module, so a re-exported module never passes for the old one.

The policy is behaviour cloning of an action chunk: one 64 px RGB frame through a small conv net,
the agent state (qpos, qvel, tcp_pose, and goal_pos where the task has one) through an MLP,
both into an MLP that predicts the next `--horizon` actions, trained with an L2 loss on the
dataset's min-max normalised actions. It is an example of the interface, not a strong baseline:
replace `ChunkPolicy` with yours and keep the forward() signature the spec names. The harness
feeds forward() float32 tensors: rgb [B, n_obs, 3, S, S] in [0, 1], state [B, n_obs, S_dim]
(scaled by the spec's normalisation), noise [B, horizon, A] from the episode's sampling seed if
the spec lists it; forward() returns [B, horizon, A], the first row for the current step.

python3-torch 1.13 (Debian) writes TorchScript that the build's libtorch 1.13 reads.
"""
import argparse
import glob
import json
import os

import h5py
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

STATE_KEYS = ["obs/agent/qpos", "obs/agent/qvel", "obs/extra/tcp_pose", "obs/extra/goal_pos"]


def load_demos(folder):
    """Every episode of the dataset in `folder`: (frames [T+1, 128, 128, 3] uint8, states
    [T+1, S] float32, actions [T, A] float32), and the task name."""
    files = glob.glob(os.path.join(folder, "trajectory*.h5"))
    if len(files) != 1:
        raise SystemExit(f"--demos '{folder}': expected one trajectory*.h5, found {len(files)}")
    meta = json.loads(open(os.path.splitext(files[0])[0] + ".json").read())
    task = meta["env_info"]["env_id"].split("-")[0]
    episodes = []
    with h5py.File(files[0], "r") as f:
        for e in meta["episodes"]:
            g = f[f"traj_{e['episode_id']}"]
            state = np.concatenate([g[k][...] for k in STATE_KEYS if k in g], axis=1)
            episodes.append((g["obs/sensor_data/base_camera/rgb"][...], state.astype(np.float32),
                             g["actions"][...].astype(np.float32)))
    return task, episodes


def resize_frames(frames, size):
    """uint8 [N, H, W, 3] -> float [N, 3, size, size] in [0, 1], an area filter as the harness
    resizes (exact for integer factors, rounded to uint8 first as it is)."""
    x = torch.from_numpy(frames).permute(0, 3, 1, 2).float()
    return torch.round(F.adaptive_avg_pool2d(x, size)) / 255.0


def make_samples(episodes, horizon, size):
    """One sample per step t: the frame and state at t, actions t .. t + horizon - 1 (the last
    action repeated past the episode's end)."""
    rgb, state, chunk = [], [], []
    for frames, states, actions in episodes:
        t_end = len(actions)
        rgb.append(resize_frames(frames[:t_end], size))
        state.append(torch.from_numpy(states[:t_end]))
        idx = np.minimum(np.arange(t_end)[:, None] + np.arange(horizon)[None, :], t_end - 1)
        chunk.append(torch.from_numpy(actions[idx]))
    return torch.cat(rgb), torch.cat(state), torch.cat(chunk)


def min_max(x):
    lo, hi = x.min(dim=0).values, x.max(dim=0).values
    # A dimension that never moves is passed through (the harness does the same for a range
    # below 1e-4: scale 1).
    return lo, torch.where(hi - lo < 1e-4, lo + 2.0, hi)


def normalise(x, lo, hi):
    return (x - (hi + lo) / 2) * (2.0 / (hi - lo))


class ChunkPolicy(nn.Module):
    """One frame + state -> `horizon` actions (normalised units)."""

    def __init__(self, state_dim, action_dim, horizon):
        super().__init__()
        self.horizon, self.action_dim = horizon, action_dim
        self.conv = nn.Sequential(
            nn.Conv2d(3, 16, 5, stride=2, padding=2), nn.ReLU(),
            nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(32, 64, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=2, padding=1), nn.ReLU())
        self.state = nn.Sequential(nn.Linear(state_dim, 64), nn.ReLU())
        self.head = nn.Sequential(nn.Linear(64 * 16 + 64, 256), nn.ReLU(),
                                  nn.Linear(256, horizon * action_dim))

    def forward(self, rgb, state):
        # rgb [B, 1, 3, 64, 64] in [0, 1], state [B, 1, S] normalised: the spec's window of one.
        image = self.conv(rgb[:, -1] * 2.0 - 1.0).flatten(1)
        x = torch.cat([image, self.state(state[:, -1])], dim=1)
        return self.head(x).view(-1, self.horizon, self.action_dim)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", required=True, help="a folder written by `mtpbench demos`")
    parser.add_argument("--out", required=True, help="OUT.pt and OUT.yaml are written")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--horizon", type=int, default=8, help="actions predicted per call")
    parser.add_argument("--act-horizon", type=int, default=4, help="of which executed")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    size = 64
    task, episodes = load_demos(args.demos)
    rgb, state, chunk = make_samples(episodes, args.horizon, size)
    s_lo, s_hi = min_max(state)
    a_lo, a_hi = min_max(chunk.flatten(0, 1))
    state_n, chunk_n = normalise(state, s_lo, s_hi), normalise(chunk, a_lo, a_hi)
    policy = ChunkPolicy(state.shape[1], chunk.shape[2], args.horizon)
    opt = torch.optim.AdamW(policy.parameters(), lr=1e-3, weight_decay=1e-4)
    gen = torch.Generator().manual_seed(args.seed)
    for step in range(args.steps):
        i = torch.randint(0, len(rgb), (args.batch,), generator=gen)
        # Random shift (pad 4, crop back), as DrQ: the frame's content, not its pixel grid.
        img = F.pad(rgb[i], (4, 4, 4, 4), mode="replicate")
        dx, dy = torch.randint(0, 9, (2,), generator=gen).tolist()
        img = img[:, :, dy:dy + size, dx:dx + size]
        loss = F.mse_loss(policy(img[:, None], state_n[i][:, None]), chunk_n[i])
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % max(1, args.steps // 10) == 0 or step == args.steps - 1:
            print(f"step {step} loss {loss.item():.4f}", flush=True)
    policy.eval()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    torch.jit.script(policy).save(args.out + ".pt")
    spec = {
        "torchscript": os.path.basename(args.out) + ".pt",
        "task": task,
        "inputs": ["rgb", "state"],
        "n_obs_steps": 1,
        "image_size": size,
        "crop_size": 0,
        "action_horizon": args.horizon,
        "act_horizon": args.act_horizon,
        "state_dim": int(state.shape[1]),
        "action_dim": int(chunk.shape[2]),
        "normalization": {"state_min": s_lo.tolist(), "state_max": s_hi.tolist(),
                          "action_min": a_lo.tolist(), "action_max": a_hi.tolist()},
    }
    with open(args.out + ".yaml", "w") as f:  # JSON is YAML: one flow-style line per key
        for key, value in spec.items():
            f.write(f"{key}: {json.dumps(value)}\n")
    print(f"wrote {args.out}.pt and {args.out}.yaml ({task}, {len(rgb)} samples)")


if __name__ == "__main__":
    main()
