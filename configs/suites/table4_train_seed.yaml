# Table IV's LiftPegUpright FP rows at another training seed: with training seed 42, FP with 9
# RGB frames succeeded 0.700 against one step's 0.460 (the paper's 9-frame FP: 0.000). The same
# recipe, demonstrations and evaluation seeds with training seed 43 measure how much of that gap
# is one training's luck (the suites' paired intervals vary the evaluation seeds only).
name: table4_train_seed
title: observation variants of FP, training seed 43
tasks: [LiftPegUpright]
methods:
  - {policy: fp_multi_obs, preset: cpu, label: FP multi-obs-steps (training seed 43)}
  - {policy: fp_single_obs, preset: cpu, label: FP single-obs-step (training seed 43)}
conditions: [clean, no_image]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 43
differences: [[fp_multi_obs, fp_single_obs]]
