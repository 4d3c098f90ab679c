// Run records: one JSON file per evaluation cell, written
// atomically (temporary file + rename) when the cell finishes, holding its per-episode outcomes,
// the fully expanded policy config, the evaluation settings, the checkpoint's content hash and
// the provenance (commit, machine, BLAS, date, wall time). Tables are generated from these only.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "bench/eval/rollout.h"
#include "policy/config.h"

namespace mtp::eval {

inline constexpr int kRecordFormatVersion = 1;

// Where a cell comes from: its place in a suite (names and labels for the tables).
struct CellIdentity {
  std::string suite;  // suite name ("" for `mtpbench eval`)
  std::string task;
  std::string method;  // the suite's method name (unique within the suite)
  std::string policy;  // registered policy name
  std::string preset;
  std::string condition = "clean";
  std::uint64_t sampling_seed = 42;
  std::string label;      // row label in tables (default: method)
  std::string paper;      // the paper's row label ("" = none)
  std::string table;      // the paper's table id: I..V, Fig5 ("" = none)
  double figure_x = 0.0;  // x value on a figure (flow steps T); 0 = not on one
  int method_index = 0;   // row order in tables
};

// 64-bit FNV-1a of a byte string, as 16 hex digits.
std::string HashText(const std::string& text);
// FNV-1a of a file's bytes ("fnv1a64:<hex>"); InputError if missing or unreadable.
std::string HashFile(const std::string& path);
// What a record fingerprints a policy file by: HashFile of a checkpoint; of a TorchScript spec,
// the spec's hash and its module's ("fnv1a64:<spec>+fnv1a64:<module>"), so editing either
// changes it.
std::string HashPolicyFile(const std::string& path);
// Current UTC time as "2026-12-16T08:00:00Z".
std::string UtcNow();

// The part of a record that decides whether an existing record stands for the same cell: what
// the policy config computes (policy::IdentityText), the checkpoint's content hash and the
// evaluation settings (resolved episode length and batch included). Threads, device, paths and
// speed-only config fields are not part of it.
std::string RecordFingerprint(const policy::PolicyConfig& config,
                              const std::string& checkpoint_hash, const EvalSettings& settings,
                              int episode_steps, int batch);
// The same, recomputed from what an existing record stores (its policy config, checkpoint hash
// and settings), so that records written before a speed-only field existed still match.
// InputError naming `where` if the record lacks them.
std::string RecordFingerprint(const nlohmann::json& record, const std::string& where);

// The identity as the record's "cell" object, and back.
nlohmann::json CellIdentityJson(const CellIdentity& id);
CellIdentity CellIdentityFromJson(const nlohmann::json& j);

// The checkpoint a record was evaluated from: its path (in a suite, relative to the store, so
// records do not carry one machine's absolute paths), content hash and the training step it was
// saved at.
struct CheckpointRef {
  std::string path;
  std::string hash;
  std::int64_t step = 0;
};

// The whole record of a finished cell.
nlohmann::json MakeRecord(const CellIdentity& id, const std::string& policy_config_yaml,
                          const CheckpointRef& checkpoint, const EvalSettings& settings,
                          const CellResult& result);

// Writes JSON to `path` atomically (parent folders created); SystemError on failure.
void WriteJsonAtomic(const std::string& path, const nlohmann::json& j);
// Writes text to `path` atomically.
void WriteTextAtomic(const std::string& path, const std::string& text);
// Reads a record; InputError naming the file if it is unreadable, not valid JSON or not a record.
nlohmann::json ReadRecord(const std::string& path);
// The record file name of a cell: <task>__<method>__<condition>__seed<seed>.json.
std::string RecordFileName(const CellIdentity& id);

}  // namespace mtp::eval
