# The main job's suite (`mtpbench run`, scripts/run-main.sh): PushCube, DP and MTP on the quick
# preset, clean and green light, 3 sampling seeds x 50 episodes; about 15 minutes on 2 cores.
name: quick
title: quick preset on PushCube
tasks: [PushCube]
methods:
  - {policy: dp, preset: quick, label: DP, paper: DP}
  - {policy: mtp, preset: quick, label: MTP, paper: MTP}
conditions: [clean, green_light]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
