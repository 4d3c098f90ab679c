#include "flow/ring_buffer.h"

#include <gtest/gtest.h>

#include "common/error.h"

namespace mtp::flow {
namespace {

// Counts calls and returns a flow that encodes the pair it was given: dx = value of prev's
// first pixel, dy = value of next's first pixel. So every stored flow says which frames it
// came from.
class FakeEstimator : public FlowEstimator {
 public:
  explicit FakeEstimator(int* calls) : calls_(calls) {}
  cv::Mat Compute(const cv::Mat& prev, const cv::Mat& next) override {
    CheckFlowInputs(prev, next);
    ++*calls_;
    return cv::Mat(prev.size(), CV_32FC2,
                   cv::Scalar(prev.at<cv::Vec3b>(0, 0)[0], next.at<cv::Vec3b>(0, 0)[0]));
  }
  std::string name() const override { return "fake"; }

 private:
  int* calls_;
};

cv::Mat Frame(int value) { return cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(value)); }

TEST(FlowRingBufferTest, OneNewFlowPerStepOldestFirstAndEpisodeReset) {
  int calls = 0;
  FlowRingBuffer rb(std::make_unique<FakeEstimator>(&calls), 3);
  EXPECT_THROW(rb.Push(Frame(1)), InputError);  // before Reset
  rb.Reset(Frame(10));
  EXPECT_EQ(calls, 0);  // the repeated first frame gives zero flows without computing
  for (int i = 0; i < 3; ++i) EXPECT_EQ(cv::norm(rb.flow(i), cv::NORM_INF), 0.0);

  rb.Push(Frame(11));
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(rb.flow(2).at<cv::Vec2f>(0, 0), cv::Vec2f(10, 11));  // newest last
  EXPECT_EQ(cv::norm(rb.flow(0), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(rb.flow(1), cv::NORM_INF), 0.0);

  for (int v = 12; v <= 15; ++v) rb.Push(Frame(v));
  EXPECT_EQ(calls, 5);  // exactly one estimator call per step, old flows never recomputed
  EXPECT_EQ(rb.computed(), 5);
  const auto flows = rb.Flows();
  ASSERT_EQ(flows.size(), 3u);
  EXPECT_EQ(flows[0].at<cv::Vec2f>(0, 0), cv::Vec2f(12, 13));
  EXPECT_EQ(flows[1].at<cv::Vec2f>(0, 0), cv::Vec2f(13, 14));
  EXPECT_EQ(flows[2].at<cv::Vec2f>(0, 0), cv::Vec2f(14, 15));

  // A new episode forgets the old one.
  rb.Reset(Frame(50));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(cv::norm(rb.flow(i), cv::NORM_INF), 0.0);
  rb.Push(Frame(51));
  EXPECT_EQ(rb.flow(2).at<cv::Vec2f>(0, 0), cv::Vec2f(50, 51));
  EXPECT_EQ(calls, 6);

  EXPECT_THROW(rb.flow(3), InputError);
  EXPECT_THROW(rb.flow(-1), InputError);
  EXPECT_THROW(rb.Push(cv::Mat(9, 8, CV_8UC3)), InputError);
  EXPECT_THROW(rb.Push(cv::Mat()), InputError);
}

TEST(FlowRingBufferTest, TheBufferKeepsItsOwnCopyOfTheLastFrame) {
  int calls = 0;
  FlowRingBuffer rb(std::make_unique<FakeEstimator>(&calls), 2);
  cv::Mat shared = Frame(1);
  rb.Reset(shared);
  shared.setTo(cv::Scalar::all(2));  // the caller reuses its buffer for the next observation
  rb.Push(shared);
  EXPECT_EQ(rb.flow(1).at<cv::Vec2f>(0, 0), cv::Vec2f(1, 2));
}

TEST(FlowRingBufferTest, NetworkInputIsClippedScaledAndOrdered) {
  int calls = 0;
  FlowRingBuffer rb(std::make_unique<FakeEstimator>(&calls), 2);
  rb.Reset(Frame(5));
  rb.Push(Frame(30));  // flow (5, 30): dy clipped to 20
  std::vector<float> in(2 * 2 * 64, -9);
  rb.ToNetworkInput(in.data());
  for (int i = 0; i < 128; ++i) EXPECT_EQ(in[i], 0.0f);           // oldest: zero flow
  for (int i = 128; i < 192; ++i) EXPECT_FLOAT_EQ(in[i], 0.25f);  // dx 5 / 20
  for (int i = 192; i < 256; ++i) EXPECT_FLOAT_EQ(in[i], 1.0f);   // dy 30 -> 20 -> 1
}

TEST(FlowToNetworkInputTest, ChannelsAreDxThenDyPlanes) {
  cv::Mat f(2, 3, CV_32FC2);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) f.at<cv::Vec2f>(y, x) = {static_cast<float>(x), -25.0f * y};
  std::vector<float> out(12);
  FlowToNetworkInput(f, out.data());
  EXPECT_FLOAT_EQ(out[0 * 3 + 2], 2 / 20.0f);
  EXPECT_FLOAT_EQ(out[1 * 3 + 1], 1 / 20.0f);
  EXPECT_FLOAT_EQ(out[6 + 0 * 3 + 0], 0.0f);
  EXPECT_FLOAT_EQ(out[6 + 1 * 3 + 0], -1.0f);
  EXPECT_THROW(FlowToNetworkInput(cv::Mat(2, 2, CV_32FC1), out.data()), InputError);
  EXPECT_THROW(FlowRingBuffer(nullptr, 2), InputError);
}

}  // namespace
}  // namespace mtp::flow
