# Recipe screening, round 1 (docs/policy.md, "Policies that look at the image"): the state
# scaling, noise on the training state and one observation step, each against the cpu preset
# as it was (min-max scaling, 2 observation steps), on PushCube and LiftPegUpright at equal cost
# (6000 steps). Judged by success on new env seeds (this suite), on the demonstrations' own
# seeds (state_own.yaml, the same checkpoints) and the vision check (no_image against clean).
name: screen_state
title: recipe screening (state scaling, state noise, observation steps)
tasks: [LiftPegUpright, PushCube]
# Each method pins its training (steps, state noise): its records stay its own when the cpu preset changes.
methods:
  - {name: fp_minmax, policy: fp, preset: cpu, label: FP min-max, overrides: {obs: {state_scaling: minmax}, train: {iterations: 6000, state_noise: 0}}}
  - {name: fp_grouped, policy: fp, preset: cpu, label: FP grouped, overrides: {obs: {state_scaling: grouped}, train: {iterations: 6000, state_noise: 0}}}
  - {name: fp_grouped_noise, policy: fp, preset: cpu, label: FP grouped + noise 0.1, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 6000}}}
  - {name: fp1_grouped, policy: fp_single_obs, preset: cpu, label: FP 1 obs step grouped, overrides: {obs: {state_scaling: grouped}, train: {iterations: 6000, state_noise: 0}}}
  - {name: dp_grouped, policy: dp, preset: cpu, label: DP grouped, overrides: {obs: {state_scaling: grouped}, train: {iterations: 6000, state_noise: 0}}}
  - {name: mtp_grouped, policy: mtp, preset: cpu, label: MTP grouped, overrides: {obs: {state_scaling: grouped}, train: {iterations: 6000, state_noise: 0}}}
conditions: [clean, no_image, green_light]
seeds: [22, 42]
episodes: 50
demos: 50
train_seed: 42
