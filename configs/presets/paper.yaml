# The paper's scale, for a GPU: ResNet18 encoders at 128 x 128,
# U-Net down_dims 256/512/1024, 30k iterations at batch 128.
obs:
  n_obs_steps: 2
  pred_horizon: 16
  act_horizon: 8
  image_size: 128
  crop_fraction: 0.9
encoder:
  type: resnet18
  feature_dim: 64
  num_keypoints: 32
unet:
  down_dims: [256, 512, 1024]
  kernel_size: 5
  n_groups: 8
  time_embed_dim: 128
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
  d_model: 128
  d_opt: 128
  mlp_ratio: 4
  dropout: 0
  cache_flow_features: true
train:
  iterations: 30000
  batch_size: 128
  lr: 1.0e-4
  weight_decay: 1.0e-6
  warmup_steps: 500
  checkpoint_every: 2000
  log_every: 50
  seed: 42
# ACT at the sizes of the original and of ManiSkill's ACT baseline (its registry entry sets
# n_obs_steps 1 and the chunk pred_horizon 30).
act:
  d_model: 512
  heads: 8
  ff_dim: 3200
  enc_layers: 4
  dec_layers: 1
  cvae_layers: 4
  dropout: 0.1
  latent_dim: 32
  kl_weight: 10
  temporal_ensemble: false
  ensemble_coeff: 0.01
