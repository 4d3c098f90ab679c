// The training loop: AdamW, cosine schedule with linear warm-up, EMA
// of the weights, gradient clipping, periodic atomic checkpoints, exact resume, a progress bar
// and a CSV log of losses.
#pragma once

#include <cstdint>
#include <string>

#include "policy/config.h"
#include "tasks/dataset.h"

namespace mtp::policy {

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
};

// Learning rate at `step` (0-based): linear warm-up from 0 over warmup_steps, then a half cosine
// to 0 at `iterations` (diffusers' get_cosine_schedule_with_warmup).
double LearningRate(const TrainConfig& train, int64_t step);
// EMA decay after `step` (0-based) optimiser steps: min(1 - (1 + step)^-power, max_decay).
double EmaDecay(const TrainConfig& train, int64_t step);

// Trains config.policy on `dataset` and writes the checkpoint, its expanded config
// (out_path + ".config.yaml") and the loss log. Every input is validated before anything is
// written. `config` dims of 0 are filled from the dataset.
TrainSummary Train(PolicyConfig config, const tasks::Dataset& dataset, const TrainOptions& options);

// Throws InputError unless `device` ("cpu", "cuda", "cuda:1") names a usable torch device.
void CheckDevice(const std::string& device);

}  // namespace mtp::policy
