// The training loop: AdamW, cosine schedule with linear warm-up, EMA
// of the weights, gradient clipping, periodic atomic checkpoints, exact resume, a progress bar
// and a CSV log of losses.
#pragma once

#include <ATen/core/Generator.h>

#include <cstdint>
#include <memory>
#include <string>

#include "policy/config.h"
#include "policy/data.h"
#include "policy/flat_params.h"
#include "tasks/dataset.h"

namespace torch::optim {
class AdamW;
class Optimizer;
}  // namespace torch::optim

namespace mtp::policy {

class Policy;

// Where a training run's time went, seconds summed over its steps.
struct TrainStageSeconds {
  double data = 0.0;       // waiting for the background loader's next batch
  double forward = 0.0;    // state noise, the policy's loss (encoders, network, sampler draws)
  double backward = 0.0;   // autograd
  double optimizer = 0.0;  // gradient clipping and AdamW
  double ema = 0.0;        // the EMA update
};

struct TrainOptions {
  std::string out_path;        // the checkpoint file written (and read on resume)
  bool resume = false;         // continue from out_path (InputError if it does not exist)
  std::string device = "cpu";  // "cpu" | "cuda" | "cuda:N"
  std::string log_path;        // CSV of losses; "" = out_path + ".log.csv"
  bool progress = true;        // draw the progress bar on stderr
  int64_t stop_after = -1;     // stop (checkpointing) once this many steps are done; -1 = run all
};

struct TrainSummary {
  int64_t start_step = 0, end_step = 0;
  double first_loss = 0.0;  // mean loss of the first log window of this run
  double last_loss = 0.0;   // mean loss of the last log window
  double seconds = 0.0;
  double samples_per_second = 0.0;
  TrainStageSeconds stages;
};

// Learning rate at `step` (0-based): linear warm-up from 0 over warmup_steps, then a half cosine
// to 0 at `iterations` (diffusers' get_cosine_schedule_with_warmup).
double LearningRate(const TrainConfig& train, int64_t step);
// EMA decay after `step` (0-based) optimiser steps: min(1 - (1 + step)^-power, max_decay).
double EmaDecay(const TrainConfig& train, int64_t step);

// One optimiser step of a policy and its EMA, shared by the training loop and the benchmarks:
// noise on the state (train.state_noise), the loss, backward, gradient clipping, AdamW at the
// schedule's learning rate, the EMA update. The policy's and the EMA's parameters are flattened
// (policy/flat_params.h) when it is built, so build it after their weights are set or restored.
class TrainingStep {
 public:
  TrainingStep(Policy* policy, Policy* ema, const TrainConfig& train);
  ~TrainingStep();
  TrainingStep(const TrainingStep&) = delete;
  TrainingStep& operator=(const TrainingStep&) = delete;

  struct Result {
    double loss = 0.0, grad_norm = 0.0, lr = 0.0;
  };
  // Step `step` (0-based) on `batch`; InputError naming the step for a bad batch or a non-finite
  // loss (the parameters are then unchanged).
  Result Run(Batch batch, int64_t step, at::Generator& gen);
  torch::optim::Optimizer& optimizer();
  TrainStageSeconds& stages() { return stages_; }

 private:
  Policy* policy_;
  TrainConfig train_;
  FlatParameters flat_, ema_flat_;
  std::unique_ptr<torch::optim::AdamW> optimizer_;
  TrainStageSeconds stages_;
};

// Trains config.policy on `dataset` and writes the checkpoint, its expanded config
// (out_path + ".config.yaml") and the loss log. Every input is validated before anything is
// written. `config` dims of 0 are filled from the dataset.
TrainSummary Train(PolicyConfig config, const tasks::Dataset& dataset, const TrainOptions& options);

// Throws InputError unless `device` ("cpu", "cuda", "cuda:1") names a usable torch device.
void CheckDevice(const std::string& device);

}  // namespace mtp::policy
