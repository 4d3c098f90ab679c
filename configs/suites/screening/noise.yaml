# Recipe screening, round 2 (docs/policy.md, "Policies that look at the image"): round 1 found
# that the grouped state scaling alone leaves FP blind on LiftPegUpright and that noise on the
# training state makes it look. Here: the noise level (0.1, 0.3), FP at twice the steps, DP (the
# method that fitted least) at four times, MTP and ACT with the noise, on PushCube and
# LiftPegUpright. Own-seed success: noise_own.yaml (the same checkpoints).
name: screen_noise
title: recipe screening (state noise level, steps, every method)
tasks: [PushCube, LiftPegUpright]
# Each method pins its training (steps, state noise): its records stay its own when the cpu preset changes.
methods:
  - {name: fp_noise03, policy: fp, preset: cpu, label: FP grouped + noise 0.3, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.3, iterations: 6000}}}
  - {name: fp_noise_12k, policy: fp, preset: cpu, label: FP grouped + noise 0.1 12k steps, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 12000}}}
  - {name: dp_noise_24k, policy: dp, preset: cpu, label: DP grouped + noise 0.1 24k steps, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 24000}}}
  - {name: mtp_noise, policy: mtp, preset: cpu, label: MTP grouped + noise 0.1, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 6000}}}
  - {name: act_noise, policy: act, preset: cpu, label: ACT grouped + noise 0.1, overrides: {obs: {state_scaling: grouped}, train: {state_noise: 0.1, iterations: 6000}}}
conditions: [clean, no_image, green_light]
seeds: [22, 42]
episodes: 50
demos: 50
train_seed: 42
