#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <set>

#include "common/config_fields.h"
#include "common/error.h"
#include "policy/config.h"
#include "policy/registry.h"
#include "tests/policy/synthetic.h"

namespace mtp::policy {
namespace {

PolicyConfig Preset(const std::string& name) {
  PolicyConfig c;
  ApplyYamlFile(PresetPath(name), &c);
  return c;
}

TEST(ConfigTest, EveryPresetLoadsAndValidates) {
  const auto names = PresetNames();
  ASSERT_EQ(names, (std::vector<std::string>{"cpu", "paper", "quick"}));
  for (const auto& name : names) {
    SCOPED_TRACE(name);
    EXPECT_NO_THROW(Preset(name).Validate());
  }
  EXPECT_EQ(Preset("paper").encoder.type, "resnet18");
  EXPECT_EQ(Preset("paper").obs.image_size, 128);
  EXPECT_EQ(Preset("paper").unet.down_dims, (std::vector<int>{256, 512, 1024}));
  EXPECT_EQ(Preset("cpu").encoder.type, "small");
}

TEST(ConfigTest, UnknownKeysAreRejectedWithTheirPath) {
  PolicyConfig c;
  try {
    ApplyYaml(YAML::Load("unet: {down_dim: [1, 2]}"), &c);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unet.down_dim"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ApplyYaml(YAML::Load("trian: {lr: 1}"), &c), InputError);
  EXPECT_THROW(ApplyYaml(YAML::Load("train: {lr: fast}"), &c), InputError);
}

TEST(ConfigTest, ValidateNamesTheBadField) {
  PolicyConfig c;
  c.unet.down_dims = {64, 100};
  try {
    c.Validate();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unet.down_dims"), std::string::npos) << e.what();
  }
  c = PolicyConfig();
  c.obs.pred_horizon = 6;  // < n_obs - 1 + act_horizon
  EXPECT_THROW(c.Validate(), InputError);
  c = PolicyConfig();
  c.encoder.type = "vit";
  EXPECT_THROW(c.Validate(), InputError);
  c = PolicyConfig();
  EXPECT_THROW(c.Validate(/*need_dims=*/true), InputError);  // action_dim 0
}

TEST(ConfigTest, ExpandedYamlRoundTripsEveryField) {
  PolicyConfig c = Preset("cpu");
  c.action_dim = 7;
  c.train.lr = 3.3e-4;
  c.train.seed = 1234567890123ULL;
  c.diffusion.sampler = "ddim";
  const std::string text = ToYamlText(c);
  const PolicyConfig back = FromYamlText<PolicyConfig>(text, "test");
  EXPECT_EQ(FlattenConfig(back), FlattenConfig(c));
  EXPECT_EQ(back.train.lr, 3.3e-4);
  EXPECT_EQ(back.train.seed, 1234567890123ULL);
  // Every field is written, defaults included.
  EXPECT_NE(text.find("ema_max_decay"), std::string::npos);
}

TEST(ConfigTest, RegistryListsVariantsAndAppliesThem) {
  const auto names = PolicyNames();
  for (const char* n :
       {"dp", "fp", "dp_single_obs", "fp_single_obs", "dp_multi_obs", "fp_multi_obs"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  }
  PolicyConfig c;
  ApplyPolicyVariant("fp_single_obs", &c);
  EXPECT_EQ(c.policy, "fp_single_obs");
  EXPECT_EQ(c.obs.n_obs_steps, 1);
  ApplyPolicyVariant("dp_multi_obs", &c);
  EXPECT_EQ(c.obs.n_obs_steps, 9);
  EXPECT_NO_THROW(c.Validate());
  EXPECT_THROW(ApplyPolicyVariant("mtp_typo", &c), InputError);
}

TEST(ConfigTest, UnknownPresetListsTheKnownOnes) {
  try {
    PresetPath("fast");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("quick"), std::string::npos) << e.what();
  }
}

// The world is part of what a config trains (its identity), and training takes it from the
// data: a config at the default world gets the dataset's, one naming another world is refused.
TEST(ConfigTest, TheWorldIsPartOfTheIdentityAndTheDataDecidesIt) {
  PolicyConfig c = synthetic::TinyConfig("dp");
  PolicyConfig grip = c;
  grip.world.finger_patch_radius = 0.1;
  EXPECT_NE(IdentityText(c), IdentityText(grip));
  EXPECT_NE(IdentityText(c).find("world.finger_patch_radius: "), std::string::npos);
  tasks::Dataset ds = synthetic::MakeDataset(2, 10);
  ds.info.world = grip.world;
  ResolveDims(ds, &c);
  EXPECT_EQ(c.world.finger_patch_radius, 0.1);
  PolicyConfig other = synthetic::TinyConfig("dp");
  other.world.finger_patch_radius = 0.05;
  try {
    ResolveDims(ds, &other);
    ADD_FAILURE() << "a config of another world trained on the data";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("finger_patch_radius"), std::string::npos) << e.what();
  }
}

// A key added after checkpoints were stored is out of the identity at the value its absence
// means (their names stay), and in it at any other.
TEST(ConfigTest, AKeyAddedLaterIsInTheIdentityOnlyAwayFromItsDefault) {
  PolicyConfig c = synthetic::TinyConfig("fp");
  EXPECT_EQ(c.train.autocast, "off");
  EXPECT_EQ(IdentityText(c).find("train.autocast"), std::string::npos);
  PolicyConfig bf16 = c;
  bf16.train.autocast = "bf16";
  EXPECT_NO_THROW(bf16.Validate());
  EXPECT_NE(IdentityText(bf16).find("train.autocast: bf16"), std::string::npos)
      << IdentityText(bf16);
  bf16.train.autocast = "fp16";
  EXPECT_THROW(bf16.Validate(), InputError);
}

// A family's identity holds its own config blocks and the shared ones, never another family's:
// an ACT default changed leaves every DP/FP/MTP checkpoint name valid, and the reverse. Each
// family's own blocks do change it.
TEST(ConfigTest, AnIdentityHoldsOnlyItsFamilysConfigBlocks) {
  struct Case {
    const char* policy;
    std::vector<std::string> own, other;
  };
  const std::vector<Case> cases = {
      {"dp", {"encoder", "unet", "diffusion", "flow_matching"}, {"mtp", "act"}},
      {"fp", {"encoder", "unet", "diffusion", "flow_matching"}, {"mtp", "act"}},
      {"mtp", {"encoder", "unet", "diffusion", "flow_matching", "mtp"}, {"act"}},
      {"act", {"encoder", "act"}, {"unet", "diffusion", "flow_matching", "mtp"}},
      {"torchscript", {}, {"encoder", "unet", "diffusion", "flow_matching", "mtp", "act"}}};
  // One field of each block, changed from its default.
  const auto change = [](const std::string& block, PolicyConfig* c) {
    if (block == "encoder") c->encoder.feature_dim += 1;
    if (block == "unet") c->unet.kernel_size += 2;
    if (block == "diffusion") c->diffusion.train_steps += 1;
    if (block == "flow_matching") c->flow_matching.n_steps += 1;
    if (block == "mtp") c->mtp.fusion = "concat";
    if (block == "act") c->act.kl_weight += 1.0;
  };
  for (const auto& k : cases) {
    SCOPED_TRACE(k.policy);
    PolicyConfig c;
    ApplyPolicyVariant(k.policy, &c);
    const std::string base = IdentityText(c);
    for (const auto& block : k.other) {
      PolicyConfig d = c;
      change(block, &d);
      EXPECT_EQ(IdentityText(d), base) << block;
      EXPECT_EQ(base.find(block + "."), std::string::npos) << block;
    }
    for (const auto& block : k.own) {
      PolicyConfig d = c;
      change(block, &d);
      EXPECT_NE(IdentityText(d), base) << block;
    }
    EXPECT_NE(base.find("train.lr: "), std::string::npos);  // the shared blocks stay
  }
  EXPECT_EQ(FamilyConfigBlocks().size(), 6u);
}

// What a run writes holds the shared blocks and its family's, no other family's (and no flow
// settings without a temporal stream), and reads back to the same identity for every registered
// policy; a record of the time every block was written reads as the same config.
TEST(ConfigTest, AStoredConfigHoldsOnlyTheBlocksItsPolicyReads) {
  const auto top_keys = [](const std::string& text) {
    std::set<std::string> keys;
    for (const auto& kv : YAML::Load(text)) keys.insert(kv.first.as<std::string>());
    return keys;
  };
  for (const auto& name : PolicyNames()) {
    SCOPED_TRACE(name);
    PolicyConfig c;
    ApplyPolicyVariant(name, &c);
    c.train.lr = 3e-4;  // a value off its default survives the round trip
    const std::string text = StoredConfigText(c);
    const auto keys = top_keys(text);
    const auto& own = FindPolicy(name).family->config_blocks;
    for (const auto& block : FamilyConfigBlocks()) {
      const bool owned = std::find(own.begin(), own.end(), block) != own.end();
      EXPECT_EQ(keys.count(block), owned ? 1u : 0u) << block;
    }
    EXPECT_EQ(keys.count("optical_flow"), c.HasTemporalStream() ? 1u : 0u);
    for (const char* shared : {"policy", "obs", "train", "world"})
      EXPECT_EQ(keys.count(shared), 1u);
    const PolicyConfig back = ReadStoredConfig(text, "stored");
    EXPECT_EQ(IdentityText(back), IdentityText(c));
    EXPECT_EQ(back.train.lr, 3e-4);
    EXPECT_EQ(IdentityText(ReadStoredConfig(ToYamlText(c), "every block")), IdentityText(c));
  }
  PolicyConfig dp;
  ApplyPolicyVariant("dp", &dp);
  EXPECT_EQ(StoredConfigText(dp).find("kl_weight"), std::string::npos);
}

}  // namespace
}  // namespace mtp::policy
