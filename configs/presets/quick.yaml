# The main job and CI smoke runs: the cpu preset's networks and recipe (grouped state scaling,
# noise on the training state; docs/policy.md, "Policies that look at the image") trained 6000
# steps, so that the main job's suite (two trainings, 12 cells) stays within about 10 minutes on
# 2 cores. 3000 steps were too few: DP 0.19 and MTP 0.14 on clean PushCube (the cpu runs learn
# to use the image between 3000 and 6000 steps).
obs:
  n_obs_steps: 2
  pred_horizon: 16
  act_horizon: 8
  image_size: 48
  crop_fraction: 0.9
  state_scaling: grouped
encoder:
  type: small
  feature_dim: 32
  num_keypoints: 16
  channels: [16, 32, 32]
unet:
  down_dims: [32, 64, 128]
  kernel_size: 5
  n_groups: 8
  time_embed_dim: 32
diffusion:
  train_steps: 100
  sampler: ddpm
  ddim_steps: 10
flow_matching:
  n_steps: 10
  time_scale: 20
# Optical-flow input of the temporal-stream policies (MTP, two-stream); T and the fusion are
# set by each variant (policy/registry.cc).
optical_flow:
  method: fast  # our TV-L1 (tvl1 = OpenCV's, the paper's call)
  clip_px: 20
mtp:
  layers: 2
  heads: 8
  d_model: 32
  d_opt: 32
  mlp_ratio: 4
  dropout: 0
  # The flow encoder is narrower than the RGB encoder (ours, for the 2-core budget: it runs on
  # T = 8 flows per sample); [] = the encoder block's channels.
  flow_channels: [16, 16, 32]
  cache_flow_features: true
train:
  iterations: 6000
  batch_size: 32
  lr: 1.0e-3
  warmup_steps: 100
  checkpoint_every: 500
  log_every: 10
  seed: 42
  state_noise: 0.1
  # One intra-op thread: measured 0.16 s/step with 1 thread vs 2.4 s/step with 2 on the shared,
  # loaded 2-core box (OpenMP barriers stall when another process holds a core); the main job
  # runs beside other work. Set 0 (all cores) on an idle machine.
  num_threads: 1
# ACT scaled down so that a training step costs about what FP's does on this preset.
act:
  d_model: 64
  heads: 4
  ff_dim: 256
  enc_layers: 2
  dec_layers: 1
  cvae_layers: 2
  dropout: 0.1
  latent_dim: 32
  kl_weight: 10
  temporal_ensemble: false
  ensemble_coeff: 0.01
