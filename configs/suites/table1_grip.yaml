# Table I in ManiSkill's grip (configs/world/maniskill_grip.yaml: the finger pads' torsional
# friction and the Franka Hand's finger colliders): the same tasks, methods, seeds and counts as
# table1.yaml, with demonstrations made, and every policy trained and evaluated, in that world
# (its own demos folders and checkpoints in the store). Compare with results/table1.
name: table1_grip
table: I
title: clean, ManiSkill's grip
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: act, preset: cpu, label: ACT, paper: ACT}
  - {policy: dp, preset: cpu, label: DP, paper: DP}
  - {policy: fp, preset: cpu, label: FP, paper: FP}
  - {policy: mtp, preset: cpu, label: MTP, paper: MTP}
conditions: [clean]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
world: configs/world/maniskill_grip.yaml
