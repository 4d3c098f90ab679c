# Recipe screening, round 2, on the demonstrations' own env seeds (0..49, first_env_seed: 0):
# the methods and checkpoints of noise.yaml, clean, one sampling seed.
name: screen_noise_own
title: recipe screening on the demonstrations' seeds (state noise level, steps, every method)
tasks: [PushCube, LiftPegUpright]
# Each method pins its training (steps, state noise): its records stay its own when the cpu preset changes.
methods:
  - {name: fp_noise03, policy: fp, preset: cpu, label: FP grouped + noise 0.3, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.3, iterations: 6000}}}
  - {name: fp_noise_12k, policy: fp, preset: cpu, label: FP grouped + noise 0.1 12k steps, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 12000}}}
  - {name: dp_noise_24k, policy: dp, preset: cpu, label: DP grouped + noise 0.1 24k steps, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 24000}}}
  - {name: mtp_noise, policy: mtp, preset: cpu, label: MTP grouped + noise 0.1, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 6000}}}
  - {name: act_noise, policy: act, preset: cpu, label: ACT grouped + noise 0.1, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 6000}}}
conditions: [clean]
seeds: [22]
episodes: 50
demos: 50
train_seed: 42
first_env_seed: 0
