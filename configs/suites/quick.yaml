# The main job's suite (`mtpbench run`, scripts/run-main.sh): PushCube, DP and MTP on the quick
# preset, clean, the vision check's no_image and green light, 3 sampling seeds x 50 episodes;
# about 10 minutes on 2 MPI ranks.
name: quick
title: quick preset on PushCube
tasks: [PushCube]
methods:
  - {policy: dp, preset: quick, label: DP, paper: DP}
  - {policy: mtp, preset: quick, label: MTP, paper: MTP}
conditions: [clean, no_image, green_light]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
