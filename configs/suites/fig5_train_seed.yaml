# Fig. 5's PokeCube at another training seed: MTP with T = 2 succeeded 0.033 at training seed 42
# where T = 4 and T = 8 succeed about 0.6. The same recipe, demonstrations and evaluation seeds
# with training seed 43 measure how much of that is one training's luck (the paired intervals
# of the suites vary the evaluation seeds only, never the training).
name: fig5_train_seed
title: flow steps T, training seed 43
tasks: [PokeCube]
methods:
  - {policy: mtp_t2, preset: cpu, label: MTP T=2 (training seed 43)}
  - {policy: mtp, preset: cpu, label: MTP T=8 (training seed 43)}
conditions: [clean, no_image]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 43
differences: [[mtp, mtp_t2]]
