#include "bench/eval/tables.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <spdlog/spdlog.h>

#include "bench/eval/record.h"
#include "common/config.h"
#include "common/error.h"
#include "common/files.h"
#include "policy/config.h"

namespace mtp::eval {
namespace fs = std::filesystem;

const std::vector<std::string>& TableTaskOrder() {
  static const std::vector<std::string> kOrder = {"LiftPegUpright", "PokeCube", "PullCube",
                                                  "PushCube", "RollBall"};
  return kOrder;
}

Interval WilsonInterval(int successes, int n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double p = static_cast<double>(successes) / n, z2 = z * z;
  const double denom = 1.0 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denom;
  const double half = z / denom * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

namespace {

void MeanStd(const std::vector<double>& v, double* mean, double* sd) {
  double m = 0.0;
  for (double x : v) m += x;
  m /= v.size();
  double ss = 0.0;
  for (double x : v) ss += (x - m) * (x - m);
  *mean = m;
  *sd = v.size() > 1 ? std::sqrt(ss / (v.size() - 1)) : 0.0;
}

}  // namespace

CellStats Summarize(const TaskCell& cell) {
  CellStats s;
  std::vector<double> rates;
  for (const auto& [seed, se] : cell.by_seed) {
    rates.push_back(se.second > 0 ? static_cast<double>(se.first) / se.second : 0.0);
    s.successes += se.first;
    s.episodes += se.second;
  }
  s.seeds = static_cast<int>(rates.size());
  s.present = !rates.empty();
  s.complete = s.present;
  for (auto seed : cell.seeds_planned) s.complete = s.complete && cell.by_seed.count(seed);
  if (s.present) MeanStd(rates, &s.mean, &s.std);
  s.wilson = WilsonInterval(s.successes, s.episodes);
  return s;
}

CellStats TableRow::Mean(const std::vector<std::string>& tasks) const {
  CellStats s;
  if (tasks.empty()) return s;
  std::set<std::uint64_t> seeds;
  bool complete = true;
  for (const auto& task : tasks) {
    auto it = cells.find(task);
    if (it == cells.end() || !Summarize(it->second).present) return s;  // a task missing
    complete = complete && Summarize(it->second).complete;
    for (const auto& [seed, se] : it->second.by_seed) seeds.insert(seed);
  }
  std::vector<double> per_seed;
  for (auto seed : seeds) {
    double sum = 0.0;
    bool all = true;
    for (const auto& task : tasks) {
      const auto& bs = cells.at(task).by_seed;
      auto it = bs.find(seed);
      if (it == bs.end()) {
        all = false;
        break;
      }
      sum += it->second.second > 0 ? static_cast<double>(it->second.first) / it->second.second : 0;
    }
    if (all) per_seed.push_back(sum / tasks.size());
  }
  double mean_of_means = 0.0;
  for (const auto& task : tasks) {
    const CellStats c = Summarize(cells.at(task));
    mean_of_means += c.mean;
    s.successes += c.successes;
    s.episodes += c.episodes;
  }
  s.present = true;
  s.complete = complete && !per_seed.empty();
  s.mean = mean_of_means / tasks.size();
  double unused;
  if (!per_seed.empty()) MeanStd(per_seed, &unused, &s.std);
  s.seeds = static_cast<int>(per_seed.size());
  s.wilson = WilsonInterval(s.successes, s.episodes);
  return s;
}

std::string ResultsTable::FileStem() const {
  return Msg("table_", id.empty() ? suite : id, "_", condition);
}

const std::map<std::string, double>* FindPaperRow(const PaperTable& paper, const std::string& id,
                                                  const std::string& condition,
                                                  const std::string& label) {
  auto it = paper.find({id, condition, label});
  if (it != paper.end()) return &it->second;
  for (const auto& [key, row] : paper)
    if (std::get<1>(key) == condition && std::get<2>(key) == label) return &row;
  return nullptr;
}

std::string DefaultPaperTablePath() { return ProjectRoot() + "/results/paper_tables.csv"; }

namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::string Fixed(double v, int digits = 3) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

template <typename T>
void AddUnique(std::vector<T>* v, const T& x) {
  if (std::find(v->begin(), v->end(), x) == v->end()) v->push_back(x);
}

}  // namespace

PaperTable ReadPaperTable(const std::string& path) {
  PaperTable t;
  std::ifstream in(path);
  if (!in) return t;
  std::string line;
  std::vector<std::string> header;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    auto f = SplitCsv(line);
    if (header.empty()) {
      header = f;
      if (header.size() < 4 || header[0] != "table" || header[1] != "condition" ||
          header[2] != "method")
        throw InputError(Msg("paper table '", path, "' line ", n,
                             ": header must start with table,condition,method"));
      continue;
    }
    if (f.size() != header.size())
      throw InputError(Msg("paper table '", path, "' line ", n, ": ", f.size(),
                           " fields, header has ", header.size()));
    auto& row = t[{f[0], f[1], f[2]}];
    for (size_t i = 3; i < f.size(); ++i) {
      if (f[i].empty()) continue;
      try {
        row[header[i]] = std::stod(f[i]);
      } catch (const std::exception&) {
        throw InputError(Msg("paper table '", path, "' line ", n, ": bad number '", f[i], "'"));
      }
    }
  }
  return t;
}

namespace {

// Every cell's vision check from the clean and no_image cells of the same method and task.
void FillVisionChecks(std::map<std::pair<std::string, std::string>, ResultsTable>* tables) {
  std::map<std::pair<std::string, std::string>, const TaskCell*> clean, no_image;
  for (const auto& [key, t] : *tables) {
    if (t.condition != "clean" && t.condition != "no_image") continue;
    auto& into = t.condition == "clean" ? clean : no_image;
    for (const auto& r : t.rows)
      for (const auto& [task, cell] : r.cells)
        if (!cell.outcomes.empty()) into[{r.method, task}] = &cell;
  }
  for (auto& [key, t] : *tables) {
    for (auto& r : t.rows) {
      for (auto& [task, cell] : r.cells) {
        VisionCheck& v = cell.vision;
        v = VisionCheck();
        auto c = clean.find({r.method, task});
        if (c == clean.end() || cell.outcomes.empty()) continue;
        v.has_clean = true;
        v.floor = NoiseFloor(c->second->outcomes);
        v.vs_clean = ChangedOutcomes(cell.outcomes, c->second->outcomes);
        v.vs_clean_d = PairedSuccessDifference(cell.outcomes, c->second->outcomes);
        auto ni = no_image.find({r.method, task});
        if (ni == no_image.end()) continue;
        v.has_no_image = true;
        v.no_image = ChangedOutcomes(ni->second->outcomes, c->second->outcomes);
        v.no_image_d = PairedSuccessDifference(ni->second->outcomes, c->second->outcomes);
      }
    }
  }
}

// Why a record does not stand for a planned cell ("" when it does): a file name the plan does not
// use (a record copied in from another suite, a leftover of an earlier plan), or content that is
// not the cell its file name says (another suite, method, policy, preset, condition or seed).
std::string WhyNotPlanned(const std::string& path, const CellIdentity& id,
                          const std::vector<CellIdentity>& planned) {
  const std::string name = fs::path(path).filename().string();
  const auto it = std::find_if(planned.begin(), planned.end(),
                               [&](const CellIdentity& p) { return RecordFileName(p) == name; });
  if (it == planned.end()) return "its file name is not a cell of the plan";
  const auto same = [](const CellIdentity& a, const CellIdentity& b) {
    return a.suite == b.suite && a.task == b.task && a.method == b.method && a.policy == b.policy &&
           a.preset == b.preset && a.condition == b.condition && a.sampling_seed == b.sampling_seed;
  };
  if (!same(id, *it))
    return Msg("its content is cell (suite '", id.suite, "', ", RecordFileName(id), ", policy '",
               id.policy, "', preset '", id.preset, "'), not the planned (suite '", it->suite,
               "', ", name, ", policy '", it->policy, "', preset '", it->preset, "')");
  return "";
}

}  // namespace

std::vector<ResultsTable> LoadTables(const std::string& dir) {
  std::vector<CellIdentity> planned;
  std::string suite_name, title;
  std::vector<std::string> condition_order;
  std::vector<std::pair<std::string, std::string>> differences;
  const fs::path plan_path = fs::path(dir) / "plan.json";
  if (fs::exists(plan_path)) {
    std::ifstream in(plan_path);
    nlohmann::json plan;
    try {
      plan = nlohmann::json::parse(in);
      suite_name = plan.value("suite", "");
      title = plan.value("title", "");
      condition_order = plan.value("conditions", std::vector<std::string>{});
      for (const auto& d : plan.value("differences", std::vector<std::vector<std::string>>{}))
        if (d.size() == 2) differences.emplace_back(d[0], d[1]);
      for (const auto& c : plan.at("cells")) planned.push_back(CellIdentityFromJson(c));
    } catch (const std::exception& e) {
      throw InputError(Msg("'", plan_path.string(), "' is not a valid plan (", e.what(), ")"));
    }
  }
  std::vector<std::pair<std::string, nlohmann::json>> records;
  const fs::path rdir = fs::path(dir) / "records";
  std::error_code ec;
  if (fs::is_directory(rdir, ec)) {
    for (const auto& e : fs::directory_iterator(rdir)) {
      if (e.path().extension() != ".json") continue;
      records.emplace_back(e.path().string(), ReadRecord(e.path().string()));
    }
  }
  if (planned.empty() && records.empty())
    throw InputError(Msg("results folder '", dir, "' holds no plan.json and no records/*.json"));
  std::sort(records.begin(), records.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });

  // Tables keyed by (paper table id, condition), in plan order, then record order.
  std::map<std::pair<std::string, std::string>, ResultsTable> tables;
  std::vector<std::pair<std::string, std::string>> order;
  auto table_of = [&](const CellIdentity& id) -> ResultsTable& {
    const auto key = std::make_pair(id.table, id.condition);
    auto it = tables.find(key);
    if (it == tables.end()) {
      ResultsTable t;
      t.id = id.table;
      t.condition = id.condition;
      t.suite = id.suite.empty() ? suite_name : id.suite;
      t.title = title;
      t.differences = differences;
      it = tables.emplace(key, t).first;
      order.push_back(key);
    }
    return it->second;
  };
  auto row_of = [&](ResultsTable& t, const CellIdentity& id) -> TableRow& {
    for (auto& r : t.rows)
      if (r.method == id.method) return r;
    TableRow r;
    r.method = id.method;
    r.label = id.label.empty() ? id.method : id.label;
    r.paper = id.paper;
    r.index = id.method_index;
    r.figure_x = id.figure_x;
    t.rows.push_back(r);
    return t.rows.back();
  };
  for (const auto& id : planned) {
    auto& t = table_of(id);
    AddUnique(&row_of(t, id).cells[id.task].seeds_planned, id.sampling_seed);
    AddUnique(&t.tasks, id.task);
    AddUnique(&t.seeds, id.sampling_seed);
  }
  for (const auto& [path, j] : records) {
    const CellIdentity id = CellIdentityFromJson(j.at("cell"));
    if (!planned.empty()) {
      const std::string why = WhyNotPlanned(path, id, planned);
      if (!why.empty()) {
        spdlog::warn("record '{}' left out of the tables: {}", path, why);
        continue;
      }
    }
    auto& t = table_of(id);
    auto& cell = row_of(t, id).cells[id.task];
    if (planned.empty()) AddUnique(&cell.seeds_planned, id.sampling_seed);
    int succ = 0, n = 0;
    auto& outcomes = cell.outcomes[id.sampling_seed];
    outcomes.clear();
    for (const auto& e : j.at("episodes")) {
      const bool success = e.at("success_once").get<bool>();
      succ += success;
      ++n;
      outcomes[e.at("env_seed").get<std::uint64_t>()] = success;
    }
    cell.by_seed[id.sampling_seed] = {succ, n};
    AddUnique(&t.tasks, id.task);
    AddUnique(&t.seeds, id.sampling_seed);
    const auto& p = j.at("provenance");
    AddUnique(&t.commits, p.value("commit", std::string("unknown")));
    AddUnique(&t.presets, id.preset);
    if (j.contains("policy_config")) {
      const policy::PolicyConfig config = policy::ReadStoredConfig(
          j.at("policy_config").get<std::string>(), Msg("record '", path, "'"));
      AddUnique(&t.worlds, sim::WorldLabel(config.world));
      if (config.HasTemporalStream()) {
        TableRow& row = row_of(t, id);
        row.flow_method = config.optical_flow.method;
        row.image_size = config.obs.image_size;
      }
    }
    AddUnique(&t.machines,
              Msg(p.value("host", std::string("?")), " (", p.value("cpu", std::string("?")), ", ",
                  p.value("cores", 0), " cores, BLAS ", p.value("blas", std::string("?")), ")"));
    AddUnique(&t.episodes, n);
    t.last_date = std::max(t.last_date, p.value("date", std::string()));
    t.wall_seconds += p.value("wall_seconds", 0.0);
    ++t.records;
  }
  FillVisionChecks(&tables);
  std::vector<ResultsTable> out;
  // Conditions in the suite's order.
  std::stable_sort(order.begin(), order.end(), [&](const auto& a, const auto& b) {
    auto pos = [&](const std::string& c) {
      auto it = std::find(condition_order.begin(), condition_order.end(), c);
      return it - condition_order.begin();
    };
    if (a.first != b.first) return a.first < b.first;
    return pos(a.second) < pos(b.second);
  });
  for (const auto& key : order) {
    ResultsTable t = tables.at(key);
    std::vector<std::string> tasks;
    for (const auto& name : TableTaskOrder())
      if (std::find(t.tasks.begin(), t.tasks.end(), name) != t.tasks.end()) tasks.push_back(name);
    for (const auto& name : t.tasks)
      if (std::find(tasks.begin(), tasks.end(), name) == tasks.end()) tasks.push_back(name);
    t.tasks = tasks;
    std::stable_sort(t.rows.begin(), t.rows.end(),
                     [](const TableRow& a, const TableRow& b) { return a.index < b.index; });
    std::sort(t.seeds.begin(), t.seeds.end());
    std::sort(t.commits.begin(), t.commits.end());
    std::sort(t.presets.begin(), t.presets.end());
    std::sort(t.machines.begin(), t.machines.end());
    std::sort(t.episodes.begin(), t.episodes.end());
    out.push_back(t);
  }
  return out;
}

namespace {

std::string CellText(const CellStats& s, bool bold) {
  if (!s.present) return "missing";
  std::string mean = Fixed(s.mean);
  if (bold) mean = "**" + mean + "**";
  std::string text =
      Msg(mean, " ± ", Fixed(s.std), " [", Fixed(s.wilson.lo), ", ", Fixed(s.wilson.hi), "]");
  if (!s.complete) text += Msg(" (", s.seeds, " seeds)*");
  return text;
}

template <typename T>
std::string JoinList(const std::vector<T>& v) {
  std::ostringstream os;
  for (size_t i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v[i];
  return os.str();
}

// World labels hold ", " themselves.
std::string JoinWorlds(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& w : v) out += (out.empty() ? "" : " | ") + w;
  return out;
}

std::string Percent(const ChangeCount& c) {
  return c.pairs > 0 ? Fixed(100.0 * c.share(), 0) + "%" : "-";
}

std::string Signed(double v) {
  if (std::fabs(v) < 5e-4) v = 0.0;  // no "+-0.000" for a negative zero or rounding to it
  return (v >= 0 ? "+" : "") + Fixed(v);
}

std::string DifferenceText(const PairedDifference& d) {
  if (!d.present) return "-";
  return Msg(Signed(d.mean), " [", Signed(d.lo), ", ", Signed(d.hi), "]");
}

// One line per row: how many outcomes the image decides (clean: the noise floor and no_image;
// another condition: the outcomes it changes against clean and the paired change of success).
std::string VisionMarkdown(const ResultsTable& t) {
  bool any = false;
  for (const auto& r : t.rows)
    for (const auto& [task, cell] : r.cells) any = any || cell.vision.has_clean;
  if (!any) return "";
  std::ostringstream os;
  const bool clean = t.condition == "clean";
  os << "### Vision check\n\n";
  if (clean) {
    os << "Outcomes (success at any step) that differ between two sampling seeds of the same env "
          "seed (the noise floor; 0% for a policy whose outcome does not depend on its sampling "
          "seed) and between no_image (a constant grey image, zero optical flow, the world as "
          "usual) and clean; then no_image's success minus clean's with a 95% paired bootstrap "
          "interval over env seeds. ";
  } else {
    os << "Outcomes that differ from clean (same env seed and sampling seed), the clean noise "
          "floor, and the change of success against clean with a 95% paired bootstrap interval "
          "over env seeds. ";
  }
  os << "† blind: no_image changes fewer than " << Fixed(kVisionFactor, 0)
     << "x the floor's share of outcomes (or fewer than " << Fixed(100 * kVisionMinShare, 0)
     << "%) and its success difference from clean has an interval that holds 0.\n\n| method |";
  for (const auto& task : t.tasks) os << " " << task << " |";
  os << "\n|---|";
  for (size_t i = 0; i < t.tasks.size(); ++i) os << "---|";
  os << "\n";
  for (const auto& r : t.rows) {
    os << "| " << r.label << " |";
    for (const auto& task : t.tasks) {
      auto it = r.cells.find(task);
      if (it == r.cells.end() || !it->second.vision.has_clean) {
        os << " - |";
        continue;
      }
      const VisionCheck& v = it->second.vision;
      std::string text = clean ? Msg("floor ", Percent(v.floor), ", no_image ",
                                     v.has_no_image ? Percent(v.no_image) : "-", "; ",
                                     v.has_no_image ? DifferenceText(v.no_image_d) : "-")
                               : Msg("changed ", Percent(v.vs_clean), " (floor ", Percent(v.floor),
                                     "); ", DifferenceText(v.vs_clean_d));
      os << " " << text << (v.blind() ? " †" : "") << " |";
    }
    os << "\n";
  }
  os << "\n";
  return os.str();
}

// One line of the paired differences: a's success minus b's per task and over the tasks' mean.
void DifferenceLine(const ResultsTable& t, const TableRow& a, const TableRow& b,
                    std::ostringstream& os) {
  os << "| " << a.label << " − " << b.label << " |";
  std::vector<std::pair<const EpisodeOutcomes*, const EpisodeOutcomes*>> pairs;
  for (const auto& task : t.tasks) {
    auto ia = a.cells.find(task), ib = b.cells.find(task);
    if (ia == a.cells.end() || ib == b.cells.end()) {
      os << " - |";
      continue;
    }
    pairs.push_back({&ia->second.outcomes, &ib->second.outcomes});
    os << " " << DifferenceText(PairedSuccessDifference(ia->second.outcomes, ib->second.outcomes))
       << " |";
  }
  os << " " << (pairs.size() == t.tasks.size() ? DifferenceText(PairedMeanDifference(pairs)) : "-")
     << " |\n";
}

const TableRow* RowOf(const ResultsTable& t, const std::string& method) {
  for (const auto& r : t.rows)
    if (r.method == method) return &r;
  return nullptr;
}

using RowPairs = std::vector<std::pair<const TableRow*, const TableRow*>>;

// The row with the best mean minus every other row with a record; the best by the tasks every
// such row has complete while some are missing (empty when there is no such task). `intro`
// says which.
RowPairs BestMinusOthers(const ResultsTable& t, std::string* intro) {
  std::vector<const TableRow*> rows;
  for (const auto& r : t.rows) {
    bool any = false;
    for (const auto& [task, cell] : r.cells) any = any || Summarize(cell).present;
    if (any) rows.push_back(&r);
  }
  std::vector<std::string> common;
  for (const auto& task : t.tasks) {
    bool all = true;
    for (const TableRow* r : rows) {
      auto it = r->cells.find(task);
      all = all && it != r->cells.end() && Summarize(it->second).complete;
    }
    if (all) common.push_back(task);
  }
  if (rows.size() < 2 || common.empty()) return {};
  const TableRow* best = rows[0];
  double best_mean = -1.0;
  for (const TableRow* r : rows) {
    const CellStats m = r->Mean(common);
    if (m.present && m.mean > best_mean) {
      best_mean = m.mean;
      best = r;
    }
  }
  RowPairs lines;
  for (const TableRow* r : rows)
    if (r != best) lines.push_back({best, r});
  *intro = best->label +
           (common.size() == t.tasks.size() ? " (best mean)"
                                            : " (best mean over " + JoinList(common) + ")") +
           " minus each other method";
  return lines;
}

// The differences the suite names (plan.json's `differences`), else BestMinusOthers.
std::string DifferencesMarkdown(const ResultsTable& t) {
  if (t.rows.size() < 2) return "";
  RowPairs lines;
  std::string intro = "Differences the suite names";
  if (t.differences.empty()) {
    lines = BestMinusOthers(t, &intro);
  } else {
    for (const auto& [a, b] : t.differences) {
      const TableRow *ra = RowOf(t, a), *rb = RowOf(t, b);
      if (ra && rb) lines.push_back({ra, rb});
    }
  }
  if (lines.empty()) return "";
  std::ostringstream os;
  os << "### Paired differences\n\n"
     << intro
     << ": success difference over the env seeds both ran (per env seed the mean over sampling "
        "seeds) [95% paired bootstrap interval over env seeds, 2000 resamples].\n\n| difference |";
  for (const auto& task : t.tasks) os << " " << task << " |";
  os << " mean |\n|---|";
  for (size_t i = 0; i <= t.tasks.size(); ++i) os << "---|";
  os << "\n";
  for (const auto& [a, b] : lines) DifferenceLine(t, *a, *b, os);
  os << "\n";
  return os.str();
}

}  // namespace

std::vector<std::string> TableFlowMethods(const ResultsTable& t) {
  std::vector<std::string> methods;
  for (const auto& r : t.rows)
    if (!r.flow_method.empty()) AddUnique(&methods, r.flow_method);
  return methods.size() >= 2 ? methods : std::vector<std::string>{};
}

FlowAccuracyInput DefaultFlowAccuracy(int image_size) {
  FlowAccuracyInput in;
  in.shown_path = Msg("results/flow_accuracy_", image_size, "px.csv");
  const std::string path = ProjectRoot() + "/" + in.shown_path;
  if (fs::is_regular_file(path)) in.methods = ReadFlowAccuracySummary(path);
  return in;
}

namespace {

int TableImageSize(const ResultsTable& t) {
  for (const auto& r : t.rows)
    if (r.image_size > 0) return r.image_size;
  return 0;
}

// Each flow row's estimator beside its success: does a better or faster flow move success?
std::string FlowMarkdown(const ResultsTable& t, const FlowAccuracyInput& flow) {
  if (TableFlowMethods(t).empty()) return "";
  const int size = TableImageSize(t);
  std::ostringstream os;
  os << "Optical flow against success: each row's flow method at the policies' " << size
     << " px frames, from `" << flow.shown_path
     << "` (`mtpbench flow-accuracy`): mean end-point error against the renderer's exact flow "
        "on the scripted experts' rollout pairs (valid pixels) and on the synthetic motions, "
        "median wall time per frame pair, and the row's mean success over tasks above.\n\n";
  if (flow.methods.empty()) {
    os << "No flow-accuracy summary at `" << flow.shown_path << "`: `mtpbench flow-accuracy --size "
       << size << " --out results/flow_accuracy_" << size << "px.md` writes it.\n\n";
    return os.str();
  }
  os << "| method | flow | rollout EPE valid (px) | synthetic EPE valid (px) | wall ms / frame "
        "pair "
        "| mean success |\n|---|---|---|---|---|---|\n";
  for (const auto& r : t.rows) {
    if (r.flow_method.empty()) continue;
    auto it = flow.methods.find(r.flow_method);
    const bool known = it != flow.methods.end() && it->second.size == r.image_size;
    auto value = [&](double FlowMethodSummary::*field, int digits) {
      return known && std::isfinite(it->second.*field) ? Fixed(it->second.*field, digits) : "n/a";
    };
    os << "| " << r.label << " | " << r.flow_method << " | "
       << value(&FlowMethodSummary::rollout_epe_valid, 3) << " | "
       << value(&FlowMethodSummary::synthetic_epe_valid, 3) << " | "
       << value(&FlowMethodSummary::wall_ms, 2) << " | " << CellText(r.Mean(t.tasks), false)
       << " |\n";
  }
  os << "\n";
  return os.str();
}

}  // namespace

std::string TableMarkdown(const ResultsTable& t, const PaperTable& paper,
                          const FlowAccuracyInput& flow) {
  std::ostringstream os;
  os << "## " << (t.id.empty() ? "Suite " + t.suite : "Table " + t.id) << ": " << t.condition;
  if (!t.title.empty()) os << " (" << t.title << ")";
  os << "\n\nSuccess rate (success at any step): mean ± std over the sampling seeds "
        "[95% Wilson interval over the pooled episodes]; best mean per column in bold; "
        "*paper* rows are the paper's numbers.\n\n";
  os << "| method |";
  for (const auto& task : t.tasks) os << " " << task << " |";
  os << " mean |\n|---|";
  for (size_t i = 0; i <= t.tasks.size(); ++i) os << "---|";
  os << "\n";
  // Best mean per column (ties all bold).
  std::vector<double> best(t.tasks.size() + 1, -1.0);
  for (const auto& r : t.rows) {
    for (size_t c = 0; c <= t.tasks.size(); ++c) {
      CellStats s;
      if (c < t.tasks.size()) {
        auto it = r.cells.find(t.tasks[c]);
        if (it != r.cells.end()) s = Summarize(it->second);
      } else {
        s = r.Mean(t.tasks);
      }
      if (s.present) best[c] = std::max(best[c], s.mean);
    }
  }
  bool any_partial = false, any_missing = false, any_blind = false;
  for (const auto& r : t.rows) {
    os << "| " << r.label << " |";
    for (size_t c = 0; c <= t.tasks.size(); ++c) {
      CellStats s;
      bool blind = false;
      if (c < t.tasks.size()) {
        auto it = r.cells.find(t.tasks[c]);
        if (it != r.cells.end()) {
          s = Summarize(it->second);
          blind = it->second.vision.blind();
        }
      } else {
        s = r.Mean(t.tasks);
      }
      any_partial = any_partial || (s.present && !s.complete);
      any_missing = any_missing || !s.present;
      any_blind = any_blind || blind;
      os << " " << CellText(s, s.present && std::fabs(s.mean - best[c]) < 1e-12)
         << (blind ? " †" : "") << " |";
    }
    os << "\n";
    const auto* row = r.paper.empty() ? nullptr : FindPaperRow(paper, t.id, t.condition, r.paper);
    if (!row) continue;
    os << "| *paper: " << r.paper << "* |";
    for (size_t c = 0; c <= t.tasks.size(); ++c) {
      const std::string key = c < t.tasks.size() ? t.tasks[c] : "mean";
      auto v = row->find(key);
      // The paper's mean is over its five tasks; show it only when we have all five too.
      const bool mean_comparable = c < t.tasks.size() || t.tasks.size() == TableTaskOrder().size();
      os << " " << (v != row->end() && mean_comparable ? "*" + Fixed(v->second) + "*" : "") << " |";
    }
    os << "\n";
  }
  os << "\n";
  if (any_partial) os << "\\* fewer sampling seeds than planned (the run is incomplete).\n";
  if (any_missing) os << "\"missing\": no record yet for that cell.\n";
  if (any_blind) os << "† blind by the vision check below.\n";
  if (any_partial || any_missing || any_blind) os << "\n";
  os << FlowMarkdown(t, flow) << VisionMarkdown(t) << DifferencesMarkdown(t);
  os << "Provenance: commit " << (t.commits.empty() ? "-" : JoinList(t.commits)) << "; preset "
     << (t.presets.empty() ? "-" : JoinList(t.presets))
     << (t.worlds.empty() || t.worlds == std::vector<std::string>{"default"}
             ? ""
             : "; world " + JoinWorlds(t.worlds))
     << "; sampling seeds " << JoinList(t.seeds) << "; episodes per cell "
     << (t.episodes.empty() ? "-" : JoinList(t.episodes)) << "; " << t.records
     << " records; machine " << (t.machines.empty() ? "-" : JoinList(t.machines))
     << "; last record " << (t.last_date.empty() ? "-" : t.last_date) << "; evaluation wall time "
     << Fixed(t.wall_seconds / 60.0, 1) << " min.\n";
  return os.str();
}

std::string TableCsv(const ResultsTable& t) {
  std::ostringstream os;
  os << "table,condition,method";
  for (const auto& task : TableTaskOrder()) os << "," << task;
  os << ",mean\n";
  for (const auto& r : t.rows) {
    os << (t.id.empty() ? t.suite : t.id) << "," << t.condition << "," << r.label;
    for (const auto& task : TableTaskOrder()) {
      os << ",";
      auto it = r.cells.find(task);
      if (it == r.cells.end()) continue;
      const CellStats s = Summarize(it->second);
      if (s.present) os << Fixed(s.mean);
    }
    const CellStats m = r.Mean(t.tasks);
    os << "," << (m.present ? Fixed(m.mean) : "") << "\n";
  }
  return os.str();
}

std::string TableDetailCsv(const ResultsTable& t) {
  std::ostringstream os;
  os << "table,condition,method,task,mean,std,wilson_lo,wilson_hi,seeds,seeds_planned,successes,"
        "episodes,changed_from_clean,noise_floor,no_image_changed,blind\n";
  for (const auto& r : t.rows) {
    auto line = [&](const std::string& task, const CellStats& s, size_t planned,
                    const VisionCheck& v) {
      os << (t.id.empty() ? t.suite : t.id) << "," << t.condition << "," << r.label << "," << task;
      if (s.present) {
        os << "," << Fixed(s.mean, 4) << "," << Fixed(s.std, 4) << "," << Fixed(s.wilson.lo, 4)
           << "," << Fixed(s.wilson.hi, 4);
      } else {
        os << ",,,,";
      }
      os << "," << s.seeds << "," << planned << "," << s.successes << "," << s.episodes;
      auto share = [](const ChangeCount& c) { return c.pairs > 0 ? Fixed(c.share(), 4) : ""; };
      os << "," << (v.has_clean ? share(v.vs_clean) : "") << ","
         << (v.has_clean ? share(v.floor) : "") << "," << (v.has_no_image ? share(v.no_image) : "")
         << "," << (v.has_clean && v.has_no_image ? (v.blind() ? "1" : "0") : "") << "\n";
    };
    size_t planned_all = 0;
    for (const auto& task : t.tasks) {
      auto it = r.cells.find(task);
      const TaskCell empty;
      const TaskCell& c = it == r.cells.end() ? empty : it->second;
      line(task, Summarize(c), c.seeds_planned.size(), c.vision);
      planned_all = std::max(planned_all, c.seeds_planned.size());
    }
    line("mean", r.Mean(t.tasks), planned_all, VisionCheck());
  }
  return os.str();
}

namespace {
// Writes only when the content changed (so unchanged records leave files and mtimes alone); a
// killed earlier write's temporary goes either way.
void WriteIfChanged(const std::string& path, const std::string& text) {
  RemoveStaleTemps(path);
  std::ifstream in(path, std::ios::binary);
  if (in) {
    std::stringstream ss;
    ss << in.rdbuf();
    if (ss.str() == text) return;
  }
  WriteTextAtomic(path, text);
}
}  // namespace

int WriteTables(const std::string& dir, const std::string& paper_csv,
                const std::string& flow_accuracy_csv) {
  const auto tables = LoadTables(dir);
  if (!flow_accuracy_csv.empty() && !fs::is_regular_file(flow_accuracy_csv))
    throw InputError(Msg("--flow-accuracy '", flow_accuracy_csv, "' is not a file"));
  // A named paper table must exist (its rows would silently vanish); the default may be absent.
  if (!paper_csv.empty() && !fs::is_regular_file(paper_csv))
    throw InputError(Msg("--paper '", paper_csv, "' is not a file"));
  const PaperTable paper = ReadPaperTable(paper_csv.empty() ? DefaultPaperTablePath() : paper_csv);
  std::string all = "# Results";
  if (!tables.empty() && !tables[0].suite.empty()) all += ": suite " + tables[0].suite;
  all +=
      "\n\nGenerated by `mtpbench tables` from the records in records/ (one per task, method, "
      "condition and sampling seed).\n\n";
  for (const auto& t : tables) {
    FlowAccuracyInput flow;
    if (!TableFlowMethods(t).empty()) {
      flow = flow_accuracy_csv.empty()
                 ? DefaultFlowAccuracy(TableImageSize(t))
                 : FlowAccuracyInput{flow_accuracy_csv, ReadFlowAccuracySummary(flow_accuracy_csv)};
    }
    const std::string md = TableMarkdown(t, paper, flow);
    const fs::path base = fs::path(dir) / "tables" / t.FileStem();
    WriteIfChanged(base.string() + ".md", md);
    WriteIfChanged(base.string() + ".csv", TableCsv(t));
    WriteIfChanged(base.string() + "_detail.csv", TableDetailCsv(t));
    all += md + "\n";
  }
  WriteIfChanged((fs::path(dir) / "tables.md").string(), all);
  return static_cast<int>(tables.size());
}

}  // namespace mtp::eval
