# Table V: MTP fusion variants (TempoFormer replaced by concatenation, by a learnt average, by
# cross-attention fusion) against MTP; cpu preset. MTP's checkpoints are table1's.
name: table5
table: V
title: MTP fusion variants
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: mtp_concat, preset: cpu, label: MTP TempoFormer->concatenate, paper: MTP TempoFormer->concatenate}
  - {policy: mtp_average, preset: cpu, label: MTP TempoFormer->average, paper: MTP TempoFormer->average}
  - {policy: mtp_cross_attention, preset: cpu, label: MTP cross-attention fusion, paper: MTP cross-attention fusion}
  - {policy: mtp, preset: cpu, label: MTP, paper: MTP}
conditions: [clean, no_image]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
# Paired differences in the tables: MTP (TempoFormer) minus each other fusion.
differences: [[mtp, mtp_concat], [mtp, mtp_average], [mtp, mtp_cross_attention]]
# Cells that are another suite's: MTP's cells are table1_default's records.
reuse: [table1_default]
