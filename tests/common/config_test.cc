#include "common/config.h"
#include "tests/temp_dir.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

namespace mtp {
namespace {

TEST(ConfigTest, ReadKeyKeepsDefaultWhenAbsentAndReadsWhenPresent) {
  const YAML::Node node = YAML::Load("lr: 0.001\nsteps: 10\n");
  double lr = 1.0;
  int steps = 0;
  int absent = 7;
  ReadKey(node, "train", "lr", &lr);
  ReadKey(node, "train", "steps", &steps);
  ReadKey(node, "train", "absent", &absent);
  EXPECT_DOUBLE_EQ(lr, 0.001);
  EXPECT_EQ(steps, 10);
  EXPECT_EQ(absent, 7);
}

TEST(ConfigTest, BadValueNamesTheKeyAndValue) {
  const YAML::Node node = YAML::Load("steps: many\n");
  int steps = 0;
  try {
    ReadKey(node, "train", "steps", &steps);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("train.steps"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("many"), std::string::npos) << e.what();
  }
}

TEST(ConfigTest, UnknownKeyIsRejectedAndListsKnownKeys) {
  const YAML::Node node = YAML::Load("lr: 1\nbatch_sise: 3\n");
  try {
    RejectUnknownKeys(node, "train", {"lr", "batch_size"});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("train.batch_sise"), std::string::npos) << msg;
    EXPECT_NE(msg.find("batch_size"), std::string::npos) << msg;
  }
  EXPECT_NO_THROW(RejectUnknownKeys(YAML::Load("lr: 1\n"), "train", {"lr"}));
}

TEST(ConfigTest, ARepeatedKeyIsRejected) {
  try {
    RejectUnknownKeys(YAML::Load("lr: 1\nepisodes: 3\nepisodes: 4\n"), "eval", {"lr", "episodes"});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "config key 'eval.episodes' is given twice");
  }
}

TEST(ConfigTest, RequireNamesFieldWhatAndValue) {
  try {
    Require(false, "train.batch_size", "> 0", -3);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "config key 'train.batch_size' must be > 0, got -3");
  }
}

TEST(ConfigTest, MissingAndMalformedFilesAreInputErrors) {
  EXPECT_THROW(LoadYamlFile("/nonexistent/dir/x.yaml"), InputError);
  const test::TempDir tmp("config_test");
  const std::string path = tmp.Path("bad.yaml");
  std::ofstream(path) << "a: [1, 2\n";
  EXPECT_THROW(LoadYamlFile(path), InputError);
}

TEST(ConfigTest, AssetPathHonoursMtpRoot) {
  setenv("MTP_ROOT", "/some/root", 1);
  EXPECT_EQ(AssetPath("robots/panda/panda.urdf"), "/some/root/assets/robots/panda/panda.urdf");
  unsetenv("MTP_ROOT");
  EXPECT_FALSE(ProjectRoot().empty());
}

}  // namespace
}  // namespace mtp
