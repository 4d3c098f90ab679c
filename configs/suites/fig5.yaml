# Fig. 5: MTP's mean success rate against the number of flow steps T in {2, 4, 6, 8} (figure_x),
# with the baselines (ACT, DP, FP: table1's checkpoints) as horizontal lines beside the paper's
# (its Table I means) and the paper's points at T = 2 and 8; cpu preset.
name: fig5
table: Fig5
title: flow steps T
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: mtp_t2, preset: cpu, label: MTP T=2, paper: MTP flow steps=2, figure_x: 2}
  - {policy: mtp_t4, preset: cpu, label: MTP T=4, figure_x: 4}
  - {policy: mtp_t6, preset: cpu, label: MTP T=6, figure_x: 6}
  - {policy: mtp, preset: cpu, label: MTP T=8, paper: MTP flow steps=8, figure_x: 8}
  - {policy: act, preset: cpu, label: ACT, paper: ACT}
  - {policy: dp, preset: cpu, label: DP, paper: DP}
  - {policy: fp, preset: cpu, label: FP, paper: FP}
conditions: [clean, no_image]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
# Paired differences in the tables: T = 8 minus each shorter history, and minus FP (Table I's best
# baseline).
differences: [[mtp, mtp_t2], [mtp, mtp_t4], [mtp, mtp_t6], [mtp, fp]]
# Cells that are another suite's: T = 8 (MTP) and the baselines are table1_default's records.
reuse: [table1_default]
