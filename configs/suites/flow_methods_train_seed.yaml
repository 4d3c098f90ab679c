# The flow-method study's PokeCube at another training seed: with training seed 42, MTP with
# OpenCV TV-L1 succeeded 0.773 against 0.633 with the fast TV-L1 and 0.613 with DIS, though the
# three estimators' rollout EPEs on PokeCube are within 0.004 px of one another. The same recipe,
# demonstrations and evaluation seeds with training seed 43 measure how much of that gap is one
# training's luck (the suites' paired intervals vary the evaluation seeds only). MTP fast at
# seed 43 is fig5_train_seed's T = 8 (reuse:); run it with that suite's store.
name: flow_methods_train_seed
title: optical-flow method of MTP, training seed 43
tasks: [PokeCube]
methods:
  - {policy: mtp_tvl1, preset: cpu, label: MTP tvl1 (training seed 43)}
  - {policy: mtp, preset: cpu, label: MTP fast (training seed 43)}
  - {policy: mtp_dis, preset: cpu, label: MTP dis (training seed 43)}
conditions: [clean, no_image]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 43
differences: [[mtp, mtp_tvl1], [mtp_dis, mtp_tvl1]]
reuse: [fig5_train_seed]
