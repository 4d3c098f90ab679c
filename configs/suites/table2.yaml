# Table II: red / green / blue light and saturation jitter, 5 tasks x {ACT, DP, FP, MTP} on the
# cpu preset, with table1's checkpoints (the same store keys).
name: table2
table: II
title: lighting and saturation
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: act, preset: cpu, label: ACT, paper: ACT}
  - {policy: dp, preset: cpu, label: DP, paper: DP}
  - {policy: fp, preset: cpu, label: FP, paper: FP}
  - {policy: mtp, preset: cpu, label: MTP, paper: MTP}
conditions: [red_light, green_light, blue_light, saturation_jitter]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
# Made in the simple fingers, the default world of the time (configs/world/simple_fingers.yaml).
world: configs/world/simple_fingers.yaml
