# Beyond the paper: MTP trained and evaluated with each optical-flow method (OpenCV TV-L1, the
# project's fast TV-L1 (MTP's default) and DIS); cpu preset, clean and the green light. The
# renderer's exact flow (mtp_gt) joins once training datasets carry ground-truth flow: today
# `mtpbench train --policy mtp_gt` is refused (demonstrations store frames, not the depth,
# segmentation and poses the exact flow needs).
name: flow_methods
title: optical-flow method of MTP
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: mtp_tvl1, preset: cpu, label: MTP tvl1}
  - {policy: mtp, preset: cpu, label: MTP fast}
  - {policy: mtp_dis, preset: cpu, label: MTP dis}
conditions: [clean, green_light]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
