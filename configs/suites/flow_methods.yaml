# Beyond the paper: MTP trained and evaluated with each optical-flow method (OpenCV TV-L1, the
# project's fast TV-L1 (MTP's default) and DIS) and with the renderer's exact flow (mtp_gt: the
# demonstrations are replayed through the renderer for training, the rollout renders it every
# step); cpu preset, clean, no_image (the vision check) and the green light.
name: flow_methods
title: optical-flow method of MTP
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: mtp_tvl1, preset: cpu, label: MTP tvl1}
  - {policy: mtp, preset: cpu, label: MTP fast}
  - {policy: mtp_dis, preset: cpu, label: MTP dis}
  - {policy: mtp_gt, preset: cpu, label: MTP ground truth}
conditions: [clean, no_image, green_light]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
# Paired differences in the tables: each flow against the paper's estimator, OpenCV TV-L1.
differences: [[mtp, mtp_tvl1], [mtp_dis, mtp_tvl1], [mtp_gt, mtp_tvl1]]
# Cells that are another suite's: MTP fast (MTP's default flow) is table2_default's records,
# green light included.
reuse: [table2_default]
