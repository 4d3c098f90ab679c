#include "flow/flo_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <random>

#include "common/error.h"
#include "tests/temp_dir.h"

namespace mtp::flow {
namespace {

std::string TempPath(const std::string& name) {
  static const test::TempDir dir("flo_io", false);
  return dir.Path(name);
}

TEST(FloIoTest, RoundTripIsExact) {
  std::mt19937_64 rng(1);
  std::normal_distribution<float> n(0, 5);
  cv::Mat f(17, 31, CV_32FC2);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) f.at<cv::Vec2f>(y, x) = {n(rng), n(rng)};
  const std::string path = TempPath("rt.flo");
  WriteFlo(path, f);
  const cv::Mat g = ReadFlo(path);
  ASSERT_EQ(g.type(), CV_32FC2);
  ASSERT_EQ(g.size(), f.size());
  EXPECT_EQ(cv::norm(f, g, cv::NORM_INF), 0.0);
  // Header as Middlebury defines it.
  std::ifstream in(path, std::ios::binary);
  float magic;
  int w, h;
  in.read(reinterpret_cast<char*>(&magic), 4);
  in.read(reinterpret_cast<char*>(&w), 4);
  in.read(reinterpret_cast<char*>(&h), 4);
  EXPECT_EQ(magic, 202021.25f);
  EXPECT_EQ(w, 31);
  EXPECT_EQ(h, 17);
  std::remove(path.c_str());
}

TEST(FloIoTest, BadFilesAreRejected) {
  EXPECT_THROW(ReadFlo(TempPath("missing.flo")), InputError);
  const std::string bad = TempPath("bad.flo");
  { std::ofstream(bad) << "this is not a flow file at all"; }
  EXPECT_THROW(ReadFlo(bad), InputError);
  // Right magic, truncated body.
  {
    std::ofstream out(bad, std::ios::binary);
    const float magic = 202021.25f;
    const int w = 4, h = 4;
    out.write(reinterpret_cast<const char*>(&magic), 4);
    out.write(reinterpret_cast<const char*>(&w), 4);
    out.write(reinterpret_cast<const char*>(&h), 4);
    out.write("abcdefgh", 8);
  }
  try {
    ReadFlo(bad);
    ADD_FAILURE() << "truncated file accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  { std::ofstream(bad, std::ios::binary).write("ab", 2); }
  EXPECT_THROW(ReadFlo(bad), InputError);
  std::remove(bad.c_str());
  EXPECT_THROW(WriteFlo(TempPath("x.flo"), cv::Mat(4, 4, CV_32FC1)), InputError);
  EXPECT_THROW(WriteFlo("/nonexistent-dir/x.flo", cv::Mat(4, 4, CV_32FC2)), SystemError);
}

TEST(FloIoTest, ColourWheelFollowsMiddleburyCoding) {
  cv::Mat f(1, 5, CV_32FC2);
  f.at<cv::Vec2f>(0, 0) = {0, 0};   // no motion: white
  f.at<cv::Vec2f>(0, 1) = {1, 0};   // right: red
  f.at<cv::Vec2f>(0, 2) = {0, 1};   // down: yellow-green side
  f.at<cv::Vec2f>(0, 3) = {-1, 0};  // left: cyan-blue side
  f.at<cv::Vec2f>(0, 4) = {0, -1};  // up
  const cv::Mat c = FlowToColor(f, 1.0f);
  ASSERT_EQ(c.type(), CV_8UC3);
  EXPECT_EQ(c.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));
  const cv::Vec3b right = c.at<cv::Vec3b>(0, 1);
  EXPECT_GT(right[0], 200);
  EXPECT_LT(right[2], 60);
  const cv::Vec3b left = c.at<cv::Vec3b>(0, 3);
  EXPECT_LT(left[0], 60);
  EXPECT_GT(left[1], 150);
  const std::string png = TempPath("viz.png");
  WriteFlowPng(png, f);
  EXPECT_TRUE(std::ifstream(png).good());
  std::remove(png.c_str());
}

}  // namespace
}  // namespace mtp::flow
