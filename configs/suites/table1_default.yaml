# Table I in the default world (the torsional grip, sim/world_config.h) on the cpu preset whose
# policies look at the image (docs/policy.md, "Policies that look at the image"): clean success,
# 5 tasks x {ACT, DP, FP, MTP}, and the vision check's no_image condition (a constant image,
# zero flow) beside it. results/table1 is the same table in the simple fingers with the old
# recipe.
name: table1_default
table: I
title: clean, default world
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: act, preset: cpu, label: ACT, paper: ACT}
  - {policy: dp, preset: cpu, label: DP, paper: DP}
  - {policy: fp, preset: cpu, label: FP, paper: FP}
  - {policy: mtp, preset: cpu, label: MTP, paper: MTP}
conditions: [clean, no_image]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
