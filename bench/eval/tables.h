// Results tables from run records only: one table
// per (paper table, condition), rows = methods, columns = tasks + the mean over tasks. A cell
// shows the mean success rate over the sampling seeds +/- their standard deviation (sample,
// n - 1) and a 95% Wilson interval over the pooled episodes; the best mean of each column is bold;
// the paper's row follows ours where the paper has one. Output is a pure function of the
// records (and plan.json, which lists the cells a suite expects), so unchanged records give
// byte-identical files.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bench/eval/flow_accuracy.h"
#include "bench/eval/paired.h"

namespace mtp::eval {

// The fixed column order of every table (the paper's, alphabetical).
const std::vector<std::string>& TableTaskOrder();

struct Interval {
  double lo = 0.0, hi = 0.0;
};
// Wilson score interval of `successes` out of `n` at normal quantile z (1.96 = 95%); n = 0 gives
// [0, 1].
Interval WilsonInterval(int successes, int n, double z = 1.959963984540054);

// The vision check of one (method, task, condition) from the cells of the same results folder
// (bench/eval/paired.h): the clean cell of the same method and task, and its no_image cell.
struct VisionCheck {
  bool has_clean = false, has_no_image = false;
  ChangeCount vs_clean;         // this condition's outcomes that differ from clean
  PairedDifference vs_clean_d;  // this condition's success minus clean's
  ChangeCount floor;            // the clean cell's noise floor (between sampling seeds)
  ChangeCount no_image;         // no_image's outcomes that differ from clean
  PairedDifference no_image_d;  // no_image's success minus clean's
  // Known (a no_image cell and a clean one) and the policy does not see (eval::Sees).
  bool blind() const { return has_clean && has_no_image && !Sees(no_image, floor, no_image_d); }
};

// Outcomes of one (method, task) of a table.
struct TaskCell {
  std::vector<std::uint64_t> seeds_planned;              // from plan.json (or the records)
  std::map<std::uint64_t, std::pair<int, int>> by_seed;  // seed -> (successes, episodes)
  EpisodeOutcomes outcomes;                              // per episode
  VisionCheck vision;
};

// Aggregate statistics of a cell or of a row's mean.
struct CellStats {
  bool present = false;   // at least one seed
  bool complete = false;  // every planned seed
  int seeds = 0;
  double mean = 0.0, std = 0.0;  // over the seeds' success rates
  int successes = 0, episodes = 0;
  Interval wilson;
};
CellStats Summarize(const TaskCell& cell);

struct TableRow {
  std::string method, label, paper;
  int index = 0;
  double figure_x = 0.0;
  // A temporal-stream row's optical-flow method and the side it computes flow at (its records'
  // optical_flow.method and obs.image_size); "" and 0 for a row without flow.
  std::string flow_method;
  int image_size = 0;
  std::map<std::string, TaskCell> cells;  // task -> outcomes
  // Mean over tasks: per seed, the mean over the tasks' rates (all tasks needed).
  CellStats Mean(const std::vector<std::string>& tasks) const;
};

struct ResultsTable {
  std::string id;  // paper table id ("" = none)
  std::string condition;
  std::string suite, title;
  std::vector<std::string> tasks;  // columns, TableTaskOrder() order
  std::vector<TableRow> rows;      // by method index
  // The paired differences to show, (a, b) method names: a's success minus b's (plan.json's
  // `differences`, the suite's); empty: the best mean minus every other row.
  std::vector<std::pair<std::string, std::string>> differences;
  // Provenance over the contributing records.
  std::vector<std::string> commits, presets, machines;
  std::vector<std::string> worlds;  // sim::WorldLabel of the records' worlds
  std::vector<std::uint64_t> seeds;
  std::vector<int> episodes;
  std::string last_date;
  double wall_seconds = 0.0;
  int records = 0;
  std::string FileStem() const;  // table_<id or suite>_<condition>
};

// The paper's numbers: (table id, condition, method label) -> task -> value ("mean" too).
using PaperTable =
    std::map<std::tuple<std::string, std::string, std::string>, std::map<std::string, double>>;
// Reads a CSV with the columns table,condition,method,<tasks...>,mean ('#' lines are comments).
// InputError naming the file for a malformed line; an absent file gives an empty table.
PaperTable ReadPaperTable(const std::string& path);
// ProjectRoot()/results/paper_tables.csv.
std::string DefaultPaperTablePath();
// The paper's row (task or "mean" -> value) for a row labelled `label` of table `id` on
// `condition`: that table's, else the same condition and label in another table (the clean DP
// row is Table I's and Table IV's); null when the paper has none.
const std::map<std::string, double>* FindPaperRow(const PaperTable& paper, const std::string& id,
                                                  const std::string& condition,
                                                  const std::string& label);

// Reads DIR/plan.json (optional) and DIR/records/*.json, and fills every cell's vision check
// from the folder's clean and no_image cells. InputError naming a bad record.
std::vector<ResultsTable> LoadTables(const std::string& results_dir);

// What a table whose rows read two or more optical-flow methods shows beside their success: the
// flow-accuracy summary (bench/eval/flow_accuracy.h) at the rows' image size. `shown_path` is
// the file as the table names it; `methods` empty when it is absent.
struct FlowAccuracyInput {
  std::string shown_path;
  std::map<std::string, FlowMethodSummary> methods;
};
// The rows' flow methods, when they are two or more (else empty).
std::vector<std::string> TableFlowMethods(const ResultsTable& t);
// The flow-accuracy summary a table at `image_size` px reads by default:
// results/flow_accuracy_<image_size>px.csv under ProjectRoot() (`mtpbench flow-accuracy --size N
// --out results/flow_accuracy_<N>px.md` writes it); its shown path is the relative one.
FlowAccuracyInput DefaultFlowAccuracy(int image_size);

std::string TableMarkdown(const ResultsTable& t, const PaperTable& paper,
                          const FlowAccuracyInput& flow = {});
// Columns of the paper's CSV: table,condition,method,<5 tasks>,mean (our means; empty = missing).
std::string TableCsv(const ResultsTable& t);
// Long form: one line per (method, task|mean) with mean, std, Wilson bounds, seeds, episodes.
std::string TableDetailCsv(const ResultsTable& t);

// Writes DIR/tables/<stem>.md, .csv, _detail.csv for every table and DIR/tables.md (all of them);
// returns the number of tables. Files whose content is unchanged are not rewritten. A table with
// rows of different flow methods reads `flow_accuracy_csv`, else DefaultFlowAccuracy() (a named
// file must exist and parse: InputError).
int WriteTables(const std::string& results_dir, const std::string& paper_csv = "",
                const std::string& flow_accuracy_csv = "");

}  // namespace mtp::eval
