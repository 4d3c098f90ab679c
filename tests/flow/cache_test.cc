#include "flow/cache.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "common/error.h"
#include "flow/synthetic.h"
#include "tests/temp_dir.h"

namespace mtp::flow {
namespace {

// Episodes of a texture translating by one pixel per frame (small, fast to compute).
struct Episodes {
  std::vector<std::vector<std::uint8_t>> data;
  std::vector<FrameSequence> seqs;
};

Episodes MakeEpisodes(int n, int frames, int size) {
  Episodes e;
  e.data.resize(n);
  for (int i = 0; i < n; ++i) {
    for (int t = 0; t < frames; ++t) {
      MotionSpec m;
      m.dx = 0.5 * t;
      const FlowPair p = MakeSyntheticPair(m, size, 100 + i);
      const cv::Mat& img = p.next;  // texture i shifted by 0.5 t px
      e.data[i].insert(e.data[i].end(), img.data, img.data + img.total() * 3);
    }
  }
  for (int i = 0; i < n; ++i) e.seqs.push_back({e.data[i].data(), frames, size, size});
  return e;
}

std::string Dataset(const std::string& name) {
  static const test::TempDir dir("flow_cache", false);
  return dir.Path(name + ".h5");
}

TEST(FlowCacheTest, ComputesInParallelMatchingSerialFlows) {
  const Episodes e = MakeEpisodes(3, 3, 32);
  FlowConfig c;
  c.method = "fast";
  const FlowCache par = ComputeFlowCache(e.seqs, c, 2);
  ASSERT_EQ(par.episodes(), 3);
  auto est = MakeFlowEstimator(c);
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(par.flows(i), 2);
    for (int t = 0; t < 2; ++t) {
      const cv::Mat ref = est->Compute(e.seqs[i].frame(t), e.seqs[i].frame(t + 1));
      EXPECT_LE(cv::norm(par.Flow(i, t), ref, cv::NORM_INF), 0.5 / kFlowCacheScale + 1e-6);
    }
  }
  // Half a pixel to the right per frame, in the interior.
  EXPECT_NEAR(par.Flow(1, 1).at<cv::Vec2f>(16, 16)[0], 0.5, 0.1);
  EXPECT_THROW(par.Flow(3, 0), InputError);
  EXPECT_THROW(par.Flow(0, 2), InputError);
}

TEST(FlowCacheTest, WrittenBesideTheDatasetReloadedAndRebuiltWhenParamsChange) {
  const Episodes e = MakeEpisodes(2, 2, 24);
  const std::string ds = Dataset("a");
  FlowConfig c;
  c.method = "fast";
  bool built = false;
  const FlowCache first = LoadOrBuildFlowCache(ds, e.seqs, c, 2, false, &built);
  EXPECT_TRUE(built);
  const std::string path = FlowCachePath(ds, c);
  EXPECT_EQ(path.rfind(ds + ".flow.fast.", 0), 0u) << path;
  EXPECT_TRUE(std::ifstream(path).good());
  const FlowCache again = LoadOrBuildFlowCache(ds, e.seqs, c, 2, false, &built);
  EXPECT_FALSE(built);
  EXPECT_EQ(cv::norm(first.Flow(1, 0), again.Flow(1, 0), cv::NORM_INF), 0.0);
  EXPECT_EQ(again.params(), CanonicalFlowParams(c));

  FlowConfig d = c;
  d.fast.warps = 2;
  EXPECT_NE(FlowCachePath(ds, d), path);  // the key changes with the parameters
  LoadOrBuildFlowCache(ds, e.seqs, d, 2, false, &built);
  EXPECT_TRUE(built);
  std::remove(FlowCachePath(ds, d).c_str());

  // Different frames under the same dataset name: rebuilt.
  const Episodes other = MakeEpisodes(2, 2, 24);
  std::vector<std::uint8_t> changed = other.data[0];
  changed[0] ^= 0xff;
  std::vector<FrameSequence> seqs = other.seqs;
  seqs[0].rgb = changed.data();
  LoadOrBuildFlowCache(ds, seqs, c, 1, false, &built);
  EXPECT_TRUE(built);
  std::remove(path.c_str());
}

TEST(FlowCacheTest, DamagedFilesAreRejectedOrRebuilt) {
  const Episodes e = MakeEpisodes(1, 2, 24);
  const std::string ds = Dataset("b");
  FlowConfig c;
  c.method = "fast";
  const std::string path = FlowCachePath(ds, c);
  { std::ofstream(path) << "garbage"; }
  EXPECT_THROW(ReadFlowCache(path), InputError);
  bool built = false;
  LoadOrBuildFlowCache(ds, e.seqs, c, 1, false, &built);
  EXPECT_TRUE(built);
  // Truncate a valid file.
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  { std::ofstream(path, std::ios::binary).write(bytes.data(), bytes.size() - 10); }
  EXPECT_THROW(ReadFlowCache(path), InputError);
  std::remove(path.c_str());
  EXPECT_THROW(ReadFlowCache(path), InputError);  // a missing input file is bad input
}

TEST(FlowCacheTest, BadEpisodesAreRejected) {
  Episodes e = MakeEpisodes(2, 2, 24);
  e.seqs[1].width = 20;
  FlowConfig c;
  c.method = "fast";
  EXPECT_THROW(ComputeFlowCache(e.seqs, c, 2), InputError);
  e.seqs[1].width = 24;
  e.seqs[1].rgb = nullptr;
  EXPECT_THROW(ComputeFlowCache(e.seqs, c, 2), InputError);
  EXPECT_THROW(ComputeFlowCache({}, c, 0), InputError);
}

}  // namespace
}  // namespace mtp::flow
