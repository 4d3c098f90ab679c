// Checkpoints: ONE file (a torch::serialize archive, written to a temporary file then renamed)
// holding the format version, the fully expanded config (YAML text), the step, the network
// weights, the EMA weights, the optimiser state, the normaliser statistics and the RNG states
// needed for exact resume.
#pragma once

#include <ATen/core/Generator.h>

#include <memory>
#include <string>

#include "policy/config.h"
#include "policy/data.h"

namespace torch::optim {
class Optimizer;
}

namespace mtp::policy {

class Policy;

constexpr int64_t kCheckpointFormatVersion = 1;

// What a checkpoint holds besides the modules.
struct CheckpointMeta {
  PolicyConfig config;
  int64_t step = 0;        // training steps completed
  uint64_t data_seed = 0;  // the batch of step s is drawn from a generator seeded by (seed, s)
};

// Writes `path` atomically. `ema` and `optimizer` may be null (then omitted).
void SaveCheckpoint(const std::string& path, const CheckpointMeta& meta, Policy& policy,
                    Policy* ema, torch::optim::Optimizer* optimizer, at::Generator* generator);

// A path ending in .yaml / .yml is a TorchScript policy's spec instead
// (policy/torchscript/torchscript_policy.h): ReadCheckpointMeta and LoadPolicy read it as they
// read a checkpoint.

// Reads the metadata; InputError naming the file if it is corrupt, truncated, not a checkpoint
// or of another format version.
CheckpointMeta ReadCheckpointMeta(const std::string& path);

// Restores the training state saved by SaveCheckpoint into objects built from the same config.
// Any of ema/optimizer/generator may be null (not restored). Returns the metadata.
CheckpointMeta RestoreCheckpoint(const std::string& path, Policy& policy, Policy* ema,
                                 torch::optim::Optimizer* optimizer, at::Generator* generator);

// Restores only the optimiser state of a checkpoint (the trainer restores the weights first and
// then flattens them, policy/flat_params.h, before it builds the optimiser). InputError naming
// the file when a stored state does not fit the optimiser's parameters.
void RestoreOptimizerState(const std::string& path, torch::optim::Optimizer* optimizer);

// A ready-to-run policy from a checkpoint (EMA weights unless use_ema is false).
std::unique_ptr<Policy> LoadPolicy(const std::string& path, const at::Device& device,
                                   bool use_ema = true);

// Throws InputError naming the checkpoint and the first key whose value differs between the
// stored and the requested config. Keys outside the identity (InIdentity: speed-only fields,
// other families' blocks, unused flow settings) and the task name are ignored (a checkpoint may
// be resumed with other thread counts, or evaluated under another task name's config).
void CheckConfigCompatible(const PolicyConfig& stored, const PolicyConfig& requested,
                           const std::string& path);

}  // namespace mtp::policy
