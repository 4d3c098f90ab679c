# Results on a 2-core CPU (Tables I-V, Fig. 5): the quick preset's networks (48 px, the small
# encoder, a narrow U-Net) with the recipe under which every method uses its image
# (docs/policy.md, "Policies that look at the image"): the agent state scaled per physical part
# (grouped; min-max per dimension turned the reset noise of the joints and the constant TCP
# orientation into a full-scale episode identifier: FP on PushCube 0.18 and blind -> 0.88),
# noise of 0.1 (normalised units) on every training state (0.96, and FP on LiftPegUpright looks
# at the image: no_image takes its success from 0.17 to 0), 2 observation steps (1: 0.28), and
# 24000 steps for every method (DP needed them: 0.29 at 6000 steps with grouped scaling, 1.00 at
# 24000 with the noise; FP 0.96 at 6000, 0.99 at 12000). Table I from nothing: `mtpbench suite
# configs/suites/table1_default.yaml --plan --ranks 2`.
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
  iterations: 24000
  batch_size: 32
  lr: 1.0e-3
  warmup_steps: 200
  checkpoint_every: 500
  log_every: 20
  seed: 42
  state_noise: 0.1
  # One intra-op thread (see quick.yaml); suites run beside other work on this box.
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
