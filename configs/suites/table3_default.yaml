# Table III in the default world: static distractors, 5 tasks x {ACT, DP, FP, MTP} with
# table1_default's checkpoints; clean and no_image again for the vision check (see
# table2_default.yaml).
name: table3_default
table: III
title: static distractors, default world
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: act, preset: cpu, label: ACT, paper: ACT}
  - {policy: dp, preset: cpu, label: DP, paper: DP}
  - {policy: fp, preset: cpu, label: FP, paper: FP}
  - {policy: mtp, preset: cpu, label: MTP, paper: MTP}
conditions: [clean, no_image, static_distractors]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
