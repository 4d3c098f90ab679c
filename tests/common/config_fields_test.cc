#include "common/config_fields.h"

#include <gtest/gtest.h>

namespace mtp {
namespace {

struct Inner {
  int steps = 3;
  std::vector<int> dims = {1, 2};
  void Describe(ConfigFields* f) {
    f->Add("steps", &steps);
    f->Add("dims", &dims);
  }
};

struct Deep {
  double rate = 0.5;
  void Describe(ConfigFields* f) { f->Add("rate", &rate); }
};

struct Middle {
  std::string name = "m";
  Deep deep;
  void Describe(ConfigFields* f) {
    f->Add("name", &name);
    f->Section("deep", &deep);
  }
};

struct Outer {
  std::string label = "x";
  bool on = false;
  Inner inner;
  Middle middle;
  void Describe(ConfigFields* f) {
    f->Add("label", &label);
    f->Add("on", &on);
    f->Section("inner", &inner);
    f->Section("middle", &middle);
  }
};

std::string ErrorOf(const std::string& yaml) {
  Outer o;
  try {
    ApplyYaml(YAML::Load(yaml), &o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigFieldsTest, OverlaysOnlyTheGivenKeysAtEveryDepth) {
  Outer o;
  ApplyYaml(YAML::Load("on: true\ninner: {steps: 9}\nmiddle: {deep: {rate: 0.25}}"), &o);
  EXPECT_TRUE(o.on);
  EXPECT_EQ(o.label, "x");
  EXPECT_EQ(o.inner.steps, 9);
  EXPECT_EQ(o.inner.dims, (std::vector<int>{1, 2}));
  EXPECT_EQ(o.middle.name, "m");
  EXPECT_DOUBLE_EQ(o.middle.deep.rate, 0.25);
}

TEST(ConfigFieldsTest, UnknownKeysAreNamedWithTheirPathAndTheKnownKeys) {
  const auto top = ErrorOf("lable: y");
  EXPECT_NE(top.find("'lable'"), std::string::npos) << top;
  EXPECT_NE(top.find("label"), std::string::npos) << top;
  const auto deep = ErrorOf("middle: {deep: {rat: 1}}");
  EXPECT_NE(deep.find("'middle.deep.rat'"), std::string::npos) << deep;
  EXPECT_NE(deep.find("rate"), std::string::npos) << deep;
  const auto section = ErrorOf("inner: 5");
  EXPECT_NE(section.find("'inner' must be a map"), std::string::npos) << section;
  const auto value = ErrorOf("inner: {steps: many}");
  EXPECT_NE(value.find("'inner.steps'"), std::string::npos) << value;
  EXPECT_NE(value.find("many"), std::string::npos) << value;
  EXPECT_EQ(ErrorOf("middle: ~"), "");  // a null section changes nothing
}

TEST(ConfigFieldsTest, ExpandedYamlRoundTripsEveryField) {
  Outer o;
  o.label = "with: colon";
  o.on = true;
  o.inner.steps = -4;
  o.inner.dims = {7};
  o.middle.deep.rate = 0.1;  // written as "0.1", read back as the same double
  const std::string text = ToYamlText(o);
  const Outer back = FromYamlText<Outer>(text, "test");
  EXPECT_EQ(FlattenConfig(back), FlattenConfig(o));
  EXPECT_EQ(back.middle.deep.rate, 0.1);
  const auto flat = FlattenConfig(o);
  EXPECT_EQ(flat.size(), 6u);
  EXPECT_EQ(flat.at("middle.deep.rate"), "0.1");
  EXPECT_EQ(flat.at("inner.dims"), "[7]");
  Deep third;
  third.rate = 1.0 / 3.0;  // needs 17 digits to read back exactly
  EXPECT_EQ(FromYamlText<Deep>(ToYamlText(third), "test").rate, 1.0 / 3.0);
  // Reading a file that does not parse names the source.
  try {
    FromYamlText<Outer>("a: [1", "record 'r.json'");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("record 'r.json'"), std::string::npos) << e.what();
  }
}

// Every "unknown X" message has one shape: where, what, the name quoted, the known list.
TEST(ConfigFieldsTest, UnknownNamesHaveOneMessage) {
  EXPECT_EQ(UnknownName("preset", "fast", {"quick", "cpu"}),
            "unknown preset 'fast' (known: quick, cpu)");
  EXPECT_EQ(UnknownName("task", "FlyCube", {"PushCube"}, "tasks[1]"),
            "tasks[1]: unknown task 'FlyCube' (known: PushCube)");
  EXPECT_EQ(UnknownName("task", "x", {"A", "B"}, "", "tasks"),
            "unknown task 'x' (known tasks: A, B)");
}

}  // namespace
}  // namespace mtp
