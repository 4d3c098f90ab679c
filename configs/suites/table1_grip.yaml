# Table I in ManiSkill's grip (configs/world/maniskill_grip.yaml: the finger pads' torsional
# friction and the Franka Hand's finger colliders): the same tasks, methods, seeds and counts as
# table1.yaml, with demonstrations made, and every policy trained and evaluated, in that world
# (its own demos folders and checkpoints in the store). Compare with results/table1.
name: table1_grip
table: I
title: clean, ManiSkill's grip
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
# The cpu preset as it was when these records were made (min-max state scaling, no state
# noise, 6000 steps); today's preset is docs/policy.md's "Policies that look at the image".
methods:
  - {policy: act, preset: cpu, label: ACT, paper: ACT, overrides: &old_recipe {obs: {state_scaling: minmax}, train: {state_noise: 0}}}
  - {policy: dp, preset: cpu, label: DP, paper: DP, overrides: *old_recipe}
  - {policy: fp, preset: cpu, label: FP, paper: FP, overrides: *old_recipe}
  - {policy: mtp, preset: cpu, label: MTP, paper: MTP, overrides: *old_recipe}
conditions: [clean]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
iterations: 6000
world: configs/world/maniskill_grip.yaml
