// Tables from hand-made records: means, deviations across seeds, Wilson intervals, bold best
// values, the paper's rows, missing and incomplete cells, and byte-identical regeneration.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "bench/eval/plot.h"
#include "bench/eval/record.h"
#include "bench/eval/tables.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "sim/world_config.h"
#include "tests/temp_dir.h"

namespace mtp::eval {
namespace {
namespace fs = std::filesystem;

// A policy config's `world` section for `world` (every field, as runs write it).
std::string WorldYaml(const sim::WorldConfig& world) {
  std::istringstream in(ToYamlText(world));
  std::string out = "world:\n", line;
  while (std::getline(in, line)) out += "  " + line + "\n";
  return out;
}

TEST(Wilson, MatchesHandComputedValues) {
  // p = 0.8, n = 50, z = 1.96: centre (p + z^2/2n) / (1 + z^2/n), half-width
  // z / (1 + z^2/n) * sqrt(p(1-p)/n + z^2/4n^2), computed by hand (Python, double precision).
  Interval w = WilsonInterval(40, 50);
  EXPECT_NEAR(w.lo, 0.6696289406777459, 1e-12);
  EXPECT_NEAR(w.hi, 0.887562499842239, 1e-12);
  w = WilsonInterval(0, 50);
  EXPECT_NEAR(w.lo, 0.0, 1e-12);
  EXPECT_NEAR(w.hi, 0.07134759913335872, 1e-12);
  w = WilsonInterval(120, 150);
  EXPECT_NEAR(w.lo, 0.7288586692020037, 1e-12);
  EXPECT_NEAR(w.hi, 0.8561591841771504, 1e-12);
  w = WilsonInterval(0, 0);
  EXPECT_EQ(w.lo, 0.0);
  EXPECT_EQ(w.hi, 1.0);
}

class TablesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir_ / "records");
    // Method A (paper label DP) and B on PullCube + PushCube, seeds 22/42/62; B's PullCube seed 62
    // has no record; method C is planned but has none.
    AddRecord("A", 0, "PushCube", 22, 40);
    AddRecord("A", 0, "PushCube", 42, 45);
    AddRecord("A", 0, "PushCube", 62, 35);
    AddRecord("A", 0, "PullCube", 22, 10);
    AddRecord("A", 0, "PullCube", 42, 10);
    AddRecord("A", 0, "PullCube", 62, 10);
    AddRecord("B", 1, "PushCube", 22, 45);
    AddRecord("B", 1, "PushCube", 42, 45);
    AddRecord("B", 1, "PushCube", 62, 45);
    AddRecord("B", 1, "PullCube", 22, 20);
    AddRecord("B", 1, "PullCube", 42, 30);
    nlohmann::json cells = nlohmann::json::array();
    for (const char* m : {"A", "B", "C"})
      for (const char* task : {"PushCube", "PullCube"})
        for (int seed : {22, 42, 62})
          cells.push_back(CellIdentityJson(Id(m, m[0] - 'A', task, seed)));
    WriteJsonAtomic(
        (dir_ / "plan.json").string(),
        {{"suite", "t"}, {"title", "test"}, {"conditions", {"clean"}}, {"cells", cells}});
    paper_ = (dir_ / "paper.csv").string();
    std::ofstream(paper_)
        << "# test\ntable,condition,method,LiftPegUpright,PokeCube,PullCube,"
           "PushCube,RollBall,mean\nI,clean,DP,0.645,0.643,0.783,0.751,0.143,0.593\n";
  }

  static CellIdentity Id(const std::string& m, int index, const std::string& task, int seed,
                         const std::string& condition = "clean") {
    CellIdentity id;
    id.condition = condition;
    id.suite = "t";
    id.task = task;
    id.method = m;
    id.policy = "fp";
    id.preset = "quick";
    id.sampling_seed = seed;
    id.label = m;
    id.paper = m == "A" ? "DP" : "";
    id.table = "I";
    id.method_index = index;
    return id;
  }
  void AddRecord(const std::string& m, int index, const std::string& task, int seed, int succ,
                 const std::string& policy_config = "policy: fp\n" +
                                                    WorldYaml(sim::WorldConfig{})) {
    std::vector<bool> outcomes(50);
    for (int i = 0; i < 50; ++i) outcomes[i] = i < succ;
    AddOutcomes(m, index, task, seed, "clean", outcomes, policy_config);
  }
  // A record whose episode i (env seed 10000 + i) succeeds where outcomes[i].
  void AddOutcomes(const std::string& m, int index, const std::string& task, int seed,
                   const std::string& condition, const std::vector<bool>& outcomes,
                   const std::string& policy_config = "policy: fp\n" +
                                                      WorldYaml(sim::WorldConfig{})) {
    CellResult r;
    for (size_t i = 0; i < outcomes.size(); ++i) {
      EpisodeOutcome e;
      e.index = static_cast<int>(i);
      e.env_seed = 10000 + i;
      e.success_once = outcomes[i];
      e.steps = 100;
      r.episodes.push_back(e);
    }
    r.episode_steps = 100;
    r.batch = static_cast<int>(outcomes.size());
    r.wall_seconds = 10.0;
    const CellIdentity id = Id(m, index, task, seed, condition);
    auto j = MakeRecord(id, policy_config, {"x.ckpt", "fnv1a64:0", 100}, EvalSettings{}, r);
    j["provenance"]["date"] = "2026-01-0" + std::to_string(index + 1) + "T00:00:00Z";
    j["provenance"]["host"] = "testhost";
    WriteJsonAtomic((dir_ / "records" / RecordFileName(id)).string(), j);
  }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  test::TempDir tmp_{"tables_test"};
  const fs::path& dir_ = tmp_.path();
  std::string paper_;
};

TEST_F(TablesTest, StatisticsOfCellsAndMeans) {
  const auto tables = LoadTables(dir_.string());
  ASSERT_EQ(tables.size(), 1u);
  const ResultsTable& t = tables[0];
  EXPECT_EQ(t.tasks, (std::vector<std::string>{"PullCube", "PushCube"}));
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[0].method, "A");
  const CellStats a_push = Summarize(t.rows[0].cells.at("PushCube"));
  EXPECT_NEAR(a_push.mean, 0.8, 1e-12);
  EXPECT_NEAR(a_push.std, 0.1, 1e-12);  // sample std of 0.8, 0.9, 0.7
  EXPECT_EQ(a_push.successes, 120);
  EXPECT_EQ(a_push.episodes, 150);
  EXPECT_NEAR(a_push.wilson.lo, 0.7288586692020037, 1e-12);
  EXPECT_TRUE(a_push.complete);
  const CellStats a_mean = t.rows[0].Mean(t.tasks);
  EXPECT_NEAR(a_mean.mean, 0.5, 1e-12);
  EXPECT_NEAR(a_mean.std, 0.05, 1e-12);  // per-seed means 0.5, 0.55, 0.45
  const CellStats b_pull = Summarize(t.rows[1].cells.at("PullCube"));
  EXPECT_NEAR(b_pull.mean, 0.5, 1e-12);
  EXPECT_NEAR(b_pull.std, std::sqrt(0.02), 1e-12);
  EXPECT_FALSE(b_pull.complete);
  EXPECT_EQ(b_pull.seeds, 2);
  const CellStats b_mean = t.rows[1].Mean(t.tasks);
  EXPECT_NEAR(b_mean.mean, 0.7, 1e-12);
  EXPECT_NEAR(b_mean.std, std::sqrt(0.005), 1e-12);  // seeds 22, 42 only: 0.65, 0.75
  EXPECT_FALSE(b_mean.complete);
  EXPECT_FALSE(t.rows[2].Mean(t.tasks).present);
}

TEST_F(TablesTest, MarkdownBoldPaperRowsAndMissingCells) {
  WriteTables(dir_.string(), paper_);
  const std::string md = Read(dir_ / "tables" / "table_I_clean.md");
  EXPECT_NE(md.find("| A | 0.200 ± 0.000 ["), std::string::npos) << md;
  EXPECT_NE(md.find("| 0.800 ± 0.100 [0.729, 0.856] | 0.500 ± 0.050 ["), std::string::npos) << md;
  EXPECT_NE(md.find("| B | **0.500** ± 0.141 ["), std::string::npos) << md;
  EXPECT_NE(md.find("(2 seeds)*"), std::string::npos) << md;
  EXPECT_NE(md.find("| **0.900** ± 0.000 ["), std::string::npos) << md;
  EXPECT_NE(md.find("| **0.700** ± 0.071 ["), std::string::npos) << md;
  EXPECT_NE(md.find("| C | missing | missing | missing |"), std::string::npos) << md;
  // The paper's row follows A's (its mean is not shown for 2 of 5 tasks).
  EXPECT_NE(md.find("| *paper: DP* | *0.783* | *0.751* |  |"), std::string::npos) << md;
  EXPECT_NE(md.find("commit "), std::string::npos);
  EXPECT_NE(md.find("11 records"), std::string::npos);
  EXPECT_NE(md.find("last record 2026-01-02T00:00:00Z"), std::string::npos);
  const std::string csv = Read(dir_ / "tables" / "table_I_clean.csv");
  EXPECT_EQ(csv,
            "table,condition,method,LiftPegUpright,PokeCube,PullCube,PushCube,RollBall,mean\n"
            "I,clean,A,,,0.200,0.800,,0.500\n"
            "I,clean,B,,,0.500,0.900,,0.700\n"
            "I,clean,C,,,,,,\n");
}

// The provenance line names the records' world only when one is not the default world.
TEST_F(TablesTest, ProvenanceNamesAWorldOtherThanTheDefault) {
  WriteTables(dir_.string(), paper_);
  EXPECT_EQ(Read(dir_ / "tables" / "table_I_clean.md").find("; world "), std::string::npos);
  sim::WorldConfig grip;
  grip.finger_patch_radius = 0.1;
  AddRecord("B", 1, "PullCube", 62, 25, "policy: fp\n" + WorldYaml(grip));
  WriteTables(dir_.string(), paper_);
  std::string md = Read(dir_ / "tables" / "table_I_clean.md");
  EXPECT_NE(md.find("; world "), std::string::npos) << md;
  EXPECT_NE(md.find("default | finger_patch_radius 0.1;"), std::string::npos) << md;
  // A config without a world section is of the world of its time: the simple fingers.
  AddRecord("B", 1, "PullCube", 62, 25, "policy: fp\n");
  WriteTables(dir_.string(), paper_);
  md = Read(dir_ / "tables" / "table_I_clean.md");
  EXPECT_NE(md.find("default | finger_patch_radius 0, robot_urdf"), std::string::npos) << md;
}

TEST_F(TablesTest, UnchangedRecordsGiveByteIdenticalFiles) {
  WriteTables(dir_.string(), paper_);
  const std::string a = Read(dir_ / "tables.md"),
                    b = Read(dir_ / "tables" / "table_I_clean_detail.csv");
  fs::remove_all(dir_ / "tables");
  fs::remove(dir_ / "tables.md");
  WriteTables(dir_.string(), paper_);
  EXPECT_EQ(Read(dir_ / "tables.md"), a);
  EXPECT_EQ(Read(dir_ / "tables" / "table_I_clean_detail.csv"), b);
  // A new record changes the table.
  AddRecord("B", 1, "PullCube", 62, 50);
  WriteTables(dir_.string(), paper_);
  EXPECT_NE(Read(dir_ / "tables.md"), a);
  EXPECT_EQ(Read(dir_ / "tables.md").find("(2 seeds)*"), std::string::npos);
}

// The vision check pairs each episode with the clean episode of the same env seed and sampling
// seed; a method whose no_image outcomes equal clean's is marked blind.
TEST_F(TablesTest, VisionCheckPairsEpisodesAndMarksBlindCells) {
  fs::remove(dir_ / "plan.json");
  fs::remove_all(dir_ / "records");
  fs::create_directories(dir_ / "records");
  // Method A: seeds 22 and 42 differ on episodes 0..4 of 50 (floor 10%); no_image flips 20 of 50
  // (40%, over 3x the floor): it sees. Method B: identical seeds (floor 0%), no_image changes
  // one episode of 50 (2% < 5%): blind. Green light: A loses episodes 0..9 (seed 22 only).
  std::vector<bool> a22(50), a42(50), a_none(50), b(50), b_none(50);
  for (int i = 0; i < 50; ++i) {
    a22[i] = i % 2 == 0;
    a42[i] = i < 5 ? !a22[i] : a22[i];
    b[i] = i < 25;
    b_none[i] = i == 0 ? false : b[i];
  }
  AddOutcomes("A", 0, "PushCube", 22, "clean", a22);
  AddOutcomes("A", 0, "PushCube", 42, "clean", a42);
  for (int seed : {22, 42}) {
    auto none = seed == 22 ? a22 : a42;
    for (int i = 10; i < 30; ++i) none[i] = !none[i];
    AddOutcomes("A", 0, "PushCube", seed, "no_image", none);
    AddOutcomes("B", 1, "PushCube", seed, "clean", b);
    AddOutcomes("B", 1, "PushCube", seed, "no_image", b_none);
  }
  auto green = a22;
  for (int i = 0; i < 10; ++i) green[i] = false;  // 5 of them were successes
  AddOutcomes("A", 0, "PushCube", 22, "green_light", green);
  AddOutcomes("A", 0, "PushCube", 42, "green_light", a42);

  const auto tables = LoadTables(dir_.string());
  ASSERT_EQ(tables.size(), 3u);
  const ResultsTable* clean = nullptr;
  const ResultsTable* light = nullptr;
  for (const auto& t : tables) {
    if (t.condition == "clean") clean = &t;
    if (t.condition == "green_light") light = &t;
  }
  ASSERT_TRUE(clean && light);
  const VisionCheck& va = clean->rows[0].cells.at("PushCube").vision;
  EXPECT_EQ(va.floor.changed, 5);
  EXPECT_EQ(va.floor.pairs, 50);
  EXPECT_EQ(va.no_image.changed, 40);
  EXPECT_EQ(va.no_image.pairs, 100);
  EXPECT_FALSE(va.blind());
  const VisionCheck& vb = clean->rows[1].cells.at("PushCube").vision;
  EXPECT_EQ(vb.floor.changed, 0);
  EXPECT_EQ(vb.no_image.changed, 2);
  EXPECT_TRUE(vb.blind());
  const VisionCheck& vg = light->rows[0].cells.at("PushCube").vision;
  EXPECT_EQ(vg.vs_clean.changed, 5);
  EXPECT_EQ(vg.vs_clean.pairs, 100);
  // Per env seed the mean over the two seeds: env seeds 10000 + {0, 2, 4, 6, 8} lose seed 22's
  // success, -0.5 each.
  EXPECT_NEAR(vg.vs_clean_d.mean, -5 * 0.5 / 50, 1e-12);
  EXPECT_LE(vg.vs_clean_d.lo, vg.vs_clean_d.mean);
  EXPECT_GE(vg.vs_clean_d.hi, vg.vs_clean_d.mean);
  EXPECT_LT(vg.vs_clean_d.hi, 0.0 + 1e-12);

  WriteTables(dir_.string(), paper_);
  const std::string md = Read(dir_ / "tables" / "table_I_clean.md");
  EXPECT_NE(md.find("### Vision check"), std::string::npos) << md;
  EXPECT_NE(md.find("| A | floor 10%, no_image 40%; "), std::string::npos) << md;
  EXPECT_NE(md.find("| B | floor 0%, no_image 2%; -0.020 ["), std::string::npos) << md;
  EXPECT_NE(md.find("] † |"), std::string::npos) << md;
  EXPECT_NE(md.find("### Paired differences"), std::string::npos) << md;
  const std::string gmd = Read(dir_ / "tables" / "table_I_green_light.md");
  EXPECT_NE(gmd.find("changed 5% (floor 10%); -0.050 ["), std::string::npos) << gmd;
  const std::string csv = Read(dir_ / "tables" / "table_I_clean_detail.csv");
  EXPECT_NE(csv.find(",0.0000,0.0000,0.0200,1\n"), std::string::npos) << csv;
}

TEST_F(TablesTest, RecordsThePlanDoesNotNameAreLeftOut) {
  const fs::path rdir = dir_ / "records";
  const std::string a_push_22 = RecordFileName(Id("A", 0, "PushCube", 22));
  // A copy under a name the plan does not use (another suite's seed), a copy of B's record under
  // B's missing cell's name (content says seed 22, name says 62), and a record whose file name is
  // planned but whose content is a condition the suite never ran.
  fs::copy_file(rdir / a_push_22, rdir / "PushCube__A__clean__seed99.json");
  fs::copy_file(rdir / RecordFileName(Id("B", 1, "PullCube", 22)),
                rdir / RecordFileName(Id("B", 1, "PullCube", 62)));
  auto purple = ReadRecord((rdir / a_push_22).string());
  purple["cell"]["condition"] = "purple";
  WriteJsonAtomic((rdir / RecordFileName(Id("C", 2, "PushCube", 22))).string(), purple);
  const auto tables = LoadTables(dir_.string());
  ASSERT_EQ(tables.size(), 1u);  // no "purple" table
  const ResultsTable& t = tables[0];
  EXPECT_EQ(t.records, 11);
  const CellStats a_push = Summarize(t.rows[0].cells.at("PushCube"));
  EXPECT_EQ(a_push.episodes, 150);  // not 200: the seed-99 copy is not pooled
  EXPECT_EQ(a_push.successes, 120);
  const CellStats b_pull = Summarize(t.rows[1].cells.at("PullCube"));
  EXPECT_EQ(b_pull.seeds, 2);  // seed 62 is still missing
  EXPECT_FALSE(t.rows[2].Mean(t.tasks).present);
}

// A table whose rows differ in their optical-flow method shows each method's EPE and time from
// the flow-accuracy summary beside the row's success, only for a summary at the rows' image
// size; without a summary it says how to make one; a table of one flow method has no section.
TEST_F(TablesTest, FlowMethodsShowTheirAccuracyBesideSuccess) {
  const fs::path md = dir_ / "tables" / "table_I_clean.md";
  WriteTables(dir_.string(), paper_);
  EXPECT_EQ(Read(md).find("Optical flow against success"), std::string::npos);
  const auto mtp = [](const std::string& method) {
    return "policy: mtp\nobs:\n  image_size: 48\noptical_flow:\n  method: " + method + "\n" +
           WorldYaml(sim::WorldConfig{});
  };
  for (const char* task : {"PushCube", "PullCube"})
    for (int seed : {22, 42, 62}) {
      AddRecord("A", 0, task, seed, 30, mtp("tvl1"));
      AddRecord("B", 1, task, seed, 20, mtp("dis"));
    }
  const std::string csv = (dir_ / "flow.csv").string();
  std::vector<FlowMethodSummary> rows(2);
  rows[0] = {"tvl1", 48, 0.095, 0.063, 0.078, 40.03, 28.05};
  rows[1] = {"dis", 128, 0.059, 0.061, 0.083, 0.53, 0.53};  // another image size
  std::ofstream(csv) << FlowAccuracySummaryCsv(rows);
  WriteTables(dir_.string(), paper_, csv);
  const std::string text = Read(md);
  EXPECT_NE(text.find("| A | tvl1 | 0.063 | 0.095 | 40.03 | 0.600 ± 0.000 ["), std::string::npos)
      << text;
  EXPECT_NE(text.find("| B | dis | n/a | n/a | n/a | 0.400 ± 0.000 ["), std::string::npos) << text;

  const auto tables = LoadTables(dir_.string());
  ASSERT_EQ(TableFlowMethods(tables[0]), (std::vector<std::string>{"tvl1", "dis"}));
  const std::string absent = TableMarkdown(tables[0], {}, FlowAccuracyInput{"none.csv", {}});
  EXPECT_NE(absent.find("No flow-accuracy summary at `none.csv`: `mtpbench flow-accuracy --size "
                        "48 --out results/flow_accuracy_48px.md` writes it."),
            std::string::npos)
      << absent;
  EXPECT_THROW(WriteTables(dir_.string(), paper_, (dir_ / "missing.csv").string()), InputError);
}

// The paired differences: without a list, the best mean minus every other row with records, the
// best taken over the tasks every such row has complete (B lacks PullCube's seed 62, so over
// PushCube alone; C has no record and no line); with the suite's list (plan.json), exactly its
// pairs, a minus b.
TEST_F(TablesTest, PairedDifferencesAreTheSuitesOrTheBestMinusTheOthers) {
  WriteTables(dir_.string(), paper_);
  std::string md = Read(dir_ / "tables" / "table_I_clean.md");
  EXPECT_NE(md.find("B (best mean over PushCube) minus each other method"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| B − A | +0.300 ["), std::string::npos) << md;  // PullCube: 0.5 - 0.2
  EXPECT_EQ(md.find("| B − C |"), std::string::npos) << md;
  nlohmann::json plan = nlohmann::json::parse(Read(dir_ / "plan.json"));
  plan["differences"] = nlohmann::json::array({nlohmann::json::array({"A", "B"})});
  WriteJsonAtomic((dir_ / "plan.json").string(), plan);
  WriteTables(dir_.string(), paper_);
  md = Read(dir_ / "tables" / "table_I_clean.md");
  EXPECT_NE(md.find("Differences the suite names: success difference"), std::string::npos) << md;
  EXPECT_NE(md.find("| A − B |"), std::string::npos) << md;
  EXPECT_EQ(md.find("| B − A |"), std::string::npos) << md;
}

// Fig. 5: the methods with a figure_x against x beside the paper's means at the same x, and
// every other method as a line beside the paper's (from its paper label, in any table).
TEST_F(TablesTest, Figure5DrawsThePapersPointsAndEveryBaseline) {
  std::string why;
  if (!GnuplotAvailable(&why)) GTEST_SKIP() << why;
  nlohmann::json plan = nlohmann::json::parse(Read(dir_ / "plan.json"));
  for (auto& c : plan["cells"]) {
    if (c["method"] == "A") {
      c["figure_x"] = 2.0;
      c["paper"] = "MTP flow steps=2";
    }
    if (c["method"] == "B") c["paper"] = "DP";
  }
  WriteJsonAtomic((dir_ / "plan.json").string(), plan);
  std::ofstream(paper_, std::ios::app) << "Fig5,clean,MTP flow steps=2,,,,,,0.594\n";
  EXPECT_EQ(WritePlots(dir_.string(), paper_), 2);  // the bar chart and Fig. 5
  const fs::path plots = dir_ / "plots";
  EXPECT_TRUE(fs::file_size(plots / "fig5_table_I_clean.png") > 0);
  EXPECT_EQ(Read(plots / "fig5_table_I_clean.dat"), "x\tmean\tstd\n2\t0.5\t0.05\n");
  EXPECT_EQ(Read(plots / "fig5_table_I_clean_paper.dat"), "x\tpaper_mean\n2\t0.594\n");
  const std::string gp = Read(plots / "fig5_table_I_clean.gp");
  EXPECT_NE(gp.find("title 'paper: MTP'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("0.7 with lines dt 2 lw 2 lc 2 title \"B 0.700\""), std::string::npos) << gp;
  EXPECT_NE(gp.find("0.593 with lines dt 3 lw 1 lc 2 title \"paper: DP 0.593\""), std::string::npos)
      << gp;
  EXPECT_EQ(gp.find("\"C "), std::string::npos) << gp;  // no record, no line
}

TEST_F(TablesTest, BadRecordIsNamed) {
  std::ofstream(dir_ / "records" / "broken.json") << "{not json";
  try {
    LoadTables(dir_.string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mtp::eval
