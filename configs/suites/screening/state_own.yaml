# Recipe screening, round 1, on the demonstrations' own env seeds (0..49, first_env_seed: 0):
# the methods and checkpoints of state.yaml, clean, one sampling seed. Success here minus
# success on new seeds is how much of a fit does not generalise.
name: screen_state_own
title: recipe screening on the demonstrations' seeds (state scaling, state noise, observation steps)
tasks: [LiftPegUpright, PushCube]
# Each method pins its training (steps, state noise): its records stay its own when the cpu preset changes.
methods:
  - {name: fp_minmax, policy: fp, preset: cpu, label: FP min-max, overrides: {obs: {state_scaling: minmax}, train: {iterations: 6000, state_noise: 0}}}
  - {name: fp_grouped, policy: fp, preset: cpu, label: FP grouped, overrides: {obs: {state_scaling: grouped}, train: {iterations: 6000, state_noise: 0}}}
  - {name: fp_grouped_noise, policy: fp, preset: cpu, label: FP grouped + noise 0.1, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 6000}}}
  - {name: fp1_grouped, policy: fp_single_obs, preset: cpu, label: FP 1 obs step grouped, overrides: {obs: {state_scaling: grouped}, train: {iterations: 6000, state_noise: 0}}}
  - {name: dp_grouped, policy: dp, preset: cpu, label: DP grouped, overrides: {obs: {state_scaling: grouped}, train: {iterations: 6000, state_noise: 0}}}
  - {name: mtp_grouped, policy: mtp, preset: cpu, label: MTP grouped, overrides: {obs: {state_scaling: grouped}, train: {iterations: 6000, state_noise: 0}}}
conditions: [clean]
seeds: [22]
episodes: 50
demos: 50
train_seed: 42
first_env_seed: 0
