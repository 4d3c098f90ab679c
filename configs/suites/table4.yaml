# Table IV: DP and FP with a single observation step, multiple observation steps (T + 1 RGB
# frames) and two streams (latest RGB frame + T optical flows, fused by concatenation); cpu preset.
name: table4
table: IV
title: observation variants of DP and FP
tasks: [LiftPegUpright, PokeCube, PullCube, PushCube, RollBall]
methods:
  - {policy: dp_single_obs, preset: cpu, label: DP single-obs-step, paper: DP single-obs-step}
  - {policy: dp_multi_obs, preset: cpu, label: DP multi-obs-steps, paper: DP multi-obs-steps}
  - {policy: dp_two_stream, preset: cpu, label: DP two-stream, paper: DP two-stream}
  - {policy: fp_single_obs, preset: cpu, label: FP single-obs-step, paper: FP single-obs-step}
  - {policy: fp_multi_obs, preset: cpu, label: FP multi-obs-steps, paper: FP multi-obs-steps}
  - {policy: fp_two_stream, preset: cpu, label: FP two-stream, paper: FP two-stream}
conditions: [clean, no_image]
seeds: [22, 42, 62]
episodes: 50
demos: 50
train_seed: 42
# Paired differences in the tables: within DP and within FP, multiple RGB frames and two streams
# against one observation step, and two streams against multiple RGB frames.
differences:
  - [dp_multi_obs, dp_single_obs]
  - [dp_two_stream, dp_single_obs]
  - [dp_two_stream, dp_multi_obs]
  - [fp_multi_obs, fp_single_obs]
  - [fp_two_stream, fp_single_obs]
  - [fp_two_stream, fp_multi_obs]
# No row is another suite's: Table I's DP and FP see 2 frames (the cpu preset's n_obs_steps), so
# the single-step rows are trained here (a `reuse: [table1_default]` finds no cell of theirs).
