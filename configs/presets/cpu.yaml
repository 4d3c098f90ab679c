# Results on a 2-core CPU: the small encoder at 64 x 64 (crop 58),
# a narrower U-Net and fewer iterations, so that a whole table finishes in hours.
obs:
  n_obs_steps: 2
  pred_horizon: 16
  act_horizon: 8
  image_size: 64
  crop_fraction: 0.9
encoder:
  type: small
  feature_dim: 64
  num_keypoints: 32
  channels: [32, 64, 128]
unet:
  down_dims: [64, 128, 256]
  kernel_size: 5
  n_groups: 8
  time_embed_dim: 64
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
  d_model: 64
  d_opt: 64
  mlp_ratio: 4
  dropout: 0
  # The flow encoder is narrower than the RGB encoder (ours, for the 2-core budget: it runs on
  # T = 8 flows per sample); [] = the encoder block's channels.
  flow_channels: [16, 32, 64]
  cache_flow_features: true
train:
  iterations: 4000
  batch_size: 64
  lr: 3.0e-4
  warmup_steps: 200
  checkpoint_every: 500
  log_every: 20
  seed: 42
# ACT scaled down so that a training step costs about what FP's does on this preset.
act:
  d_model: 128
  heads: 8
  ff_dim: 512
  enc_layers: 2
  dec_layers: 1
  cvae_layers: 2
  dropout: 0.1
  latent_dim: 32
  kl_weight: 10
  temporal_ensemble: false
  ensemble_coeff: 0.01
