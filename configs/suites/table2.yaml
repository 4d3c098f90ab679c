# Table II: red / green / blue light and saturation jitter, 5 tasks x {ACT, DP, FP, MTP} on the
# cpu preset, with table1's checkpoints (the same store keys).
name: table2
table: II
title: lighting and saturation
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
# The cpu preset as it was when these records were made (min-max state scaling, no state
# noise, 6000 steps); today's preset is docs/policy.md's "Policies that look at the image".
methods:
  - {policy: act, preset: cpu, label: ACT, paper: ACT, overrides: &old_recipe {obs: {state_scaling: minmax}, train: {state_noise: 0}}}
  - {policy: dp, preset: cpu, label: DP, paper: DP, overrides: *old_recipe}
  - {policy: fp, preset: cpu, label: FP, paper: FP, overrides: *old_recipe}
  - {policy: mtp, preset: cpu, label: MTP, paper: MTP, overrides: *old_recipe}
conditions: [red_light, green_light, blue_light, saturation_jitter]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
iterations: 6000
# Made in the simple fingers, the default world of the time (configs/world/simple_fingers.yaml).
world: configs/world/simple_fingers.yaml
