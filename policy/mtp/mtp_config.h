// The MTP family's config block (policy/mtp/: MTP, its fusion and flow-step variants and the
// DP/FP two-stream baselines), its checks and its family entry. No torch here.
#pragma once

#include <string>
#include <vector>

#include "policy/config_fwd.h"

namespace mtp::policy {

// MTP and the two-stream variants (policy/mtp/). The flow tokens come from
// one image encoder with 2 input channels shared by the T flows (the encoder block's type,
// channels and keypoints; its output width is d_model).
struct MtpConfig {
  // How the T flow tokens become f_opt: tempoformer (N self-attention blocks, then a learnable
  // [CLS] query cross-attending over the tokens, then an MLP) | concat (the T tokens
  // concatenated, then the MLP) | average (f_opt = sum_i w_i f_i, learnable w of length T) |
  // cross_attention (f_spat as the query over the tokens, then the MLP) | two_stream (the T
  // tokens concatenated straight into the condition: the DP/FP two-stream baselines).
  std::string fusion = "tempoformer";
  // The action head on concat(f_spat, f_opt, state): flow_matching (CFM, Euler sampling, as FP)
  // | diffusion (DDPM/DDIM, as DP; the diffusion block applies).
  std::string head = "flow_matching";
  int layers = 2;          // TempoFormer blocks (N)
  int heads = 8;           // attention heads (d_model must be a multiple)
  int d_model = 64;        // flow-token width (the flow encoder's feature_dim)
  int d_opt = 64;          // width of f_opt (d_o) after the MLP
  double mlp_ratio = 4.0;  // hidden width of the block and pooling MLPs = mlp_ratio * d_model
  double dropout = 0.0;    // in attention and MLPs (training only; draws libtorch's default RNG)
  // Flow-encoder channels ("small" encoder only); [] = the encoder block's channels.
  std::vector<int> flow_channels;
  // Encode each new flow once when it arrives and keep the T features per episode (inference);
  // off = encode all T flows at every chunk. Same result either way.
  bool cache_flow_features = true;
  void Describe(ConfigFields* f);
};

// MTP's config checks (the mtp block, the U-Net head's, one observation step); InputError naming
// the field.
void ValidateMtpConfig(const PolicyConfig& config);
// The two-stream policies: the blocks they read (the U-Net family's and mtp), a temporal stream.
const PolicyFamily& MtpFamily();

}  // namespace mtp::policy
