# Table II in the default world: red / green / blue light and saturation jitter, 5 tasks x
# {ACT, DP, FP, MTP} with table1_default's checkpoints (the same store keys). clean and no_image
# are evaluated again (the same records as table1_default's) so that this folder's vision check
# pairs every perturbed episode with its clean one.
name: table2_default
table: II
title: lighting and saturation, default world
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: act, preset: cpu, label: ACT, paper: ACT}
  - {policy: dp, preset: cpu, label: DP, paper: DP}
  - {policy: fp, preset: cpu, label: FP, paper: FP}
  - {policy: mtp, preset: cpu, label: MTP, paper: MTP}
conditions: [clean, no_image, red_light, green_light, blue_light, saturation_jitter]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
