// Renderer tests on a hand-built scene (no physics): colours, segmentation against the pinhole
// projection, metric depth, determinism, and the error when no EGL device exists.
#include "sim/render/renderer.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "common/error.h"
#include "sim/render/camera.h"
#include "tests/sim/render/example_scene.h"
#include "tests/sim/render/shared_renderer.h"

namespace mtp::sim {
namespace {

// Writes `rgb` to $MTP_RENDER_TEST_DUMP/<name>.png when that variable is set (for eyeballing).
void MaybeDump(const std::string& name, const cv::Mat& rgb) {
  if (const char* dir = std::getenv("MTP_RENDER_TEST_DUMP")) {
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite(std::string(dir) + "/" + name + ".png", bgr);
  }
}

// LP_NUM_THREADS as the user set it before any renderer existed (read at program start).
const char* const kUserLlvmpipeThreads = std::getenv("LP_NUM_THREADS");
const std::string kUserLlvmpipeThreadsValue = kUserLlvmpipeThreads ? kUserLlvmpipeThreads : "";

RenderOutput RenderAll(const ExampleScene& ex, const Camera& cam, const Lights& lights = {}) {
  Renderer& r = SharedRenderer();
  r.SetScene(ex.scene);
  RenderOutput out;
  r.Render(ex.poses, cam, lights, {true, true, true}, &out);
  return out;
}

// Compares the cube's segmentation mask with the convex hull of its 8 projected corners.
// Returns {mask area, hull area, pixels where mask and rasterised hull disagree}.
std::array<double, 3> CompareCubeMask(const ExampleScene& ex, const Camera& cam,
                                      const RenderOutput& out) {
  const cv::Mat mask = out.segmentation == 4;
  std::vector<cv::Point2f> corners;
  const Eigen::Isometry3d pose = ex.poses[ex.cube_body].ToIsometry();
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c((i & 1 ? 1 : -1) * 0.02, (i & 2 ? 1 : -1) * 0.02,
                            (i & 4 ? 1 : -1) * 0.02);
    const Eigen::Vector3d uv = ProjectToImage(cam, pose * c);
    corners.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(corners, hull);
  // Pixel-centre rasterisation of the hull (the rule GL uses), compared pixel by pixel.
  cv::Mat hull_mask = cv::Mat::zeros(cam.height, cam.width, CV_8U);
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u)
      if (cv::pointPolygonTest(hull, cv::Point2f(u + 0.5f, v + 0.5f), false) > 0)
        hull_mask.at<uint8_t>(v, u) = 255;
  cv::Mat diff;
  cv::bitwise_xor(mask, hull_mask, diff);
  return {static_cast<double>(cv::countNonZero(mask)), cv::contourArea(hull),
          static_cast<double>(cv::countNonZero(diff))};
}

TEST(Renderer, CubeIsBlueAndItsMaskMatchesThePinholeProjection) {
  for (const Eigen::Vector2d& xy :
       {Eigen::Vector2d(0.05, 0.05), Eigen::Vector2d(-0.1, -0.08), Eigen::Vector2d(0.1, 0.1)}) {
    const ExampleScene ex = MakeExampleScene(xy, {xy.x() + 0.2, xy.y()});
    const Camera cam;  // PushCube's policy camera: (0.3, 0, 0.6) -> (-0.1, 0, 0.1), 128 x 128
    const RenderOutput out = RenderAll(ex, cam);
    MaybeDump("cube", out.rgb);
    ASSERT_EQ(out.rgb.type(), CV_8UC3);
    ASSERT_EQ(out.rgb.rows, 128);
    const auto [mask_area, hull_area, disagree] = CompareCubeMask(ex, cam, out);
    ASSERT_GT(mask_area, 10);
    // The cube covers only ~20-40 pixels here, so area is the meaningful measure at this size;
    // the pixel-by-pixel check runs below at 512 x 512.
    EXPECT_NEAR(mask_area, hull_area, 0.1 * hull_area) << xy.transpose();
    EXPECT_LE(disagree, 0.1 * hull_area + 4) << xy.transpose();

    // Every cube pixel is blue: blue dominates red and green.
    const cv::Mat mask = out.segmentation == 4;
    for (int v = 0; v < 128; ++v)
      for (int u = 0; u < 128; ++u)
        if (mask.at<uint8_t>(v, u)) {
          const cv::Vec3b p = out.rgb.at<cv::Vec3b>(v, u);
          EXPECT_GT(p[2], p[0] + 40) << u << "," << v;
          EXPECT_GT(p[2], p[1] + 20) << u << "," << v;
        }

    Camera big = cam;  // same view at 512 x 512: the mask must match the hull pixel by pixel
    big.width = big.height = 512;
    const RenderOutput out512 = RenderAll(ex, big);
    const auto [area512, hull512, disagree512] = CompareCubeMask(ex, big, out512);
    EXPECT_NEAR(area512, hull512, 0.03 * hull512);
    EXPECT_LT(disagree512, 0.1 * hull512);
  }
}

TEST(Renderer, DepthAtATablePointEqualsTheGeometricDistance) {
  const ExampleScene ex = MakeExampleScene({0.05, 0.05}, {0.25, 0.05});
  const Camera cam;
  const RenderOutput out = RenderAll(ex, cam);
  const Eigen::Isometry3d w2c = WorldToCamera(cam);
  int checked = 0;
  for (const auto& px : {cv::Point(64, 64), cv::Point(20, 110), cv::Point(110, 90)}) {
    ASSERT_EQ(out.segmentation.at<int>(px), 2) << "pixel " << px << " should see the table";
    // Ray through the pixel centre, intersected with the table top z = 0.
    const Eigen::Vector3d dir = UnprojectFromImage(cam, px.x + 0.5, px.y + 0.5, 1.0) - cam.eye;
    const Eigen::Vector3d hit = cam.eye + dir * (-cam.eye.z() / dir.z());
    const double expected = (w2c * hit).z();
    EXPECT_NEAR(out.depth.at<float>(px), expected, 1e-3) << px;
    ++checked;
  }
  EXPECT_EQ(checked, 3);
}

TEST(Renderer, TwoRendersOfTheSameStateAreByteIdentical) {
  const ExampleScene ex = MakeExampleScene({0.0, -0.05}, {0.2, -0.05});
  Renderer& r = SharedRenderer();
  r.SetScene(ex.scene);
  RenderOutput a, b, other;
  r.Render(ex.poses, Camera{}, Lights{}, {true, true, true}, &a);
  ScenePoses moved = ex.poses;
  moved[ex.cube_body].p.x() += 0.03;
  r.Render(moved, Camera{}, Lights{}, {true, true, true}, &other);  // something else in between
  r.Render(ex.poses, Camera{}, Lights{}, {true, true, true}, &b);
  ASSERT_EQ(a.rgb.total(), b.rgb.total());
  EXPECT_EQ(0, std::memcmp(a.rgb.data, b.rgb.data, a.rgb.total() * a.rgb.elemSize()));
  EXPECT_EQ(0, std::memcmp(a.depth.data, b.depth.data, a.depth.total() * a.depth.elemSize()));
  EXPECT_EQ(0, std::memcmp(a.segmentation.data, b.segmentation.data,
                           a.segmentation.total() * a.segmentation.elemSize()));
  EXPECT_NE(0, std::memcmp(a.rgb.data, other.rgb.data, a.rgb.total() * a.rgb.elemSize()));
}

TEST(Renderer, KeptFramesAreNotOverwritten) {
  const ExampleScene ex = MakeExampleScene({0.0, 0.0}, {0.2, 0.0});
  Renderer& r = SharedRenderer();
  r.SetScene(ex.scene);
  RenderOutput out;
  r.Render(ex.poses, Camera{}, Lights{}, {}, &out);
  const cv::Mat kept = out.rgb;  // shallow copy, as a frame history would hold it
  const cv::Mat snapshot = kept.clone();
  ScenePoses moved = ex.poses;
  moved[ex.cube_body].p.y() += 0.05;
  r.Render(moved, Camera{}, Lights{}, {}, &out);
  EXPECT_EQ(cv::norm(kept, snapshot, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(out.rgb, snapshot, cv::NORM_INF), 0.0);
  EXPECT_TRUE(out.depth.empty());  // not requested
}

TEST(Renderer, TargetRingsAreRedAndWhite) {
  ExampleScene ex = MakeExampleScene({0.2, 0.3}, {-0.1, 0.0});
  // A task may give the goal actor a red colour: the rings stay red and white regardless.
  ex.scene.bodies[ex.goal_body].geoms[0].color = {194.f / 255, 19.f / 255, 22.f / 255, 1};
  Camera top;  // straight above the goal, looking down
  top.eye = Eigen::Vector3d(-0.1, 0.0, 0.3);
  top.target = Eigen::Vector3d(-0.1, 0.0, 0.0);
  top.fovy = 0.8;
  const RenderOutput out = RenderAll(ex, top);
  MaybeDump("target", out.rgb);
  // Along the image centre row: centre ring red, next ring white.
  const Eigen::Vector3d c = ProjectToImage(top, Eigen::Vector3d(-0.1, 0.0, 0.001));
  const Eigen::Vector3d r = ProjectToImage(top, Eigen::Vector3d(-0.1 + 0.03, 0.0, 0.001));
  const cv::Vec3b centre = out.rgb.at<cv::Vec3b>(static_cast<int>(c.y()), static_cast<int>(c.x()));
  const cv::Vec3b white = out.rgb.at<cv::Vec3b>(static_cast<int>(r.y()), static_cast<int>(r.x()));
  EXPECT_GT(centre[0], 2 * centre[1]);
  EXPECT_GT(white[1], 200);
  EXPECT_GT(white[2], 200);
  EXPECT_EQ(out.segmentation.at<int>(static_cast<int>(c.y()), static_cast<int>(c.x())), 3);
}

TEST(Renderer, RedLightRaisesRedOverGreenPlusBlue) {
  const ExampleScene ex = MakeExampleScene({0.05, 0.05}, {0.25, 0.05});
  Lights red;
  for (auto& d : red.directional) d.color = Eigen::Vector3f(1, 0, 0);
  const RenderOutput clean = RenderAll(ex, Camera{}), tinted = RenderAll(ex, Camera{}, red);
  MaybeDump("red_light", tinted.rgb);
  auto ratio = [](const cv::Mat& rgb) {
    const cv::Scalar m = cv::mean(rgb);
    return m[0] / (m[1] + m[2]);
  };
  EXPECT_GT(ratio(tinted.rgb), 1.5 * ratio(clean.rgb));
}

TEST(Renderer, ShadowsAndMsaaRender) {
  const ExampleScene ex = MakeExampleScene({0.05, 0.05}, {0.25, 0.05});
  RendererConfig cfg;
  cfg.msaa_samples = 4;
  auto r = Renderer::Create(cfg);
  r->SetScene(ex.scene);
  Lights lights;
  lights.shadows = true;
  RenderOutput shadowed, plain;
  r->Render(ex.poses, Camera{}, lights, {true, true, true}, &shadowed);
  r->Render(ex.poses, Camera{}, Lights{}, {true, true, true}, &plain);
  MaybeDump("shadows_msaa", shadowed.rgb);
  // The cube casts a shadow: some table pixels get darker, none brighter.
  cv::Mat gs, gp;
  cv::cvtColor(shadowed.rgb, gs, cv::COLOR_RGB2GRAY);
  cv::cvtColor(plain.rgb, gp, cv::COLOR_RGB2GRAY);
  cv::Mat darker = (gs + 10 < gp) & (plain.segmentation == 2);
  EXPECT_GT(cv::countNonZero(darker), 5);
  EXPECT_EQ(cv::countNonZero((gs > gp + 2) & (plain.segmentation == 2)), 0);
  // Ids are not averaged by multisampling.
  EXPECT_EQ(cv::norm(shadowed.segmentation, plain.segmentation, cv::NORM_INF), 0.0);
}

TEST(Renderer, BadInputIsRejected) {
  const ExampleScene ex = MakeExampleScene({0.0, 0.0}, {0.2, 0.0});
  Renderer& r = SharedRenderer();
  r.SetScene(ex.scene);
  RenderOutput out;
  ScenePoses short_poses(ex.poses.begin(), ex.poses.end() - 1);
  EXPECT_THROW(r.Render(short_poses, Camera{}, Lights{}, {}, &out), InputError);
  Camera bad;
  bad.fovy = 0;
  EXPECT_THROW(r.Render(ex.poses, bad, Lights{}, {}, &out), InputError);
  SceneDescription tex = ex.scene;
  tex.bodies[0].geoms[0].texture = "marble";
  EXPECT_THROW(r.SetScene(tex), InputError);
}

TEST(Renderer, NoEglDeviceGivesAOneLineSystemError) {
  RendererConfig cfg;
  cfg.device = "none";
  try {
    Renderer::Create(cfg);
    FAIL() << "expected SystemError";
  } catch (const SystemError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("no EGL device"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  cfg.device = "99";
  EXPECT_THROW(Renderer::Create(cfg), SystemError);
  cfg.device = "gpu0";
  EXPECT_THROW(Renderer::Create(cfg), InputError);
}

TEST(Renderer, SurfacelessFallbackRendersTheSameImage) {
  const ExampleScene ex = MakeExampleScene({0.05, 0.05}, {0.25, 0.05});
  RendererConfig cfg;
  cfg.device = "surfaceless";
  std::unique_ptr<Renderer> r;
  try {
    r = Renderer::Create(cfg);
  } catch (const SystemError& e) {
    GTEST_SKIP() << "no surfaceless Mesa platform here: " << e.what();
  }
  EXPECT_NE(r->device_description().find("SURFACELESS"), std::string::npos);
  r->SetScene(ex.scene);
  RenderOutput a;
  r->Render(ex.poses, Camera{}, Lights{}, {}, &a);
  const RenderOutput b = RenderAll(ex, Camera{});
  // Same software rasteriser behind both platforms when the device is Mesa's.
  if (SharedRenderer().device_description().find("Mesa software") != std::string::npos) {
    EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0);
  }
}

TEST(Renderer, PandaMeshesRenderWithTheirOwnIds) {
  const ExampleScene ex = MakeExampleScene({0.05, 0.05}, {0.25, 0.05}, /*with_robot=*/true);
  // The rest pose (kPandaRestQpos) puts the TCP (hand + 0.1034 along hand z) near (0, 0, 0.17),
  // pointing down.
  const Pose& hand = ex.poses[ex.poses.size() - 3];
  const Eigen::Vector3d tcp = hand.ToIsometry() * Eigen::Vector3d(0, 0, 0.1034);
  EXPECT_NEAR((tcp - Eigen::Vector3d(0, 0, 0.17)).norm(), 0, 0.03) << tcp.transpose();
  EXPECT_LT((hand.q * Eigen::Vector3d::UnitZ()).z(), -0.99);
  Camera human;
  human.eye = Eigen::Vector3d(0.6, 0.7, 0.6);
  human.target = Eigen::Vector3d(0, 0, 0.35);
  human.width = human.height = 512;
  human.fovy = 1.0;
  const RenderOutput out = RenderAll(ex, human);
  MaybeDump("robot_human", out.rgb);
  int links_seen = 0;
  for (int id = 10; id <= 20; ++id) links_seen += cv::countNonZero(out.segmentation == id) > 0;
  EXPECT_GE(links_seen, 10);
  // Links are white (neutral grey in shade: the (1, 1, -1) light points away from this camera).
  const cv::Scalar m = cv::mean(out.rgb, out.segmentation == 11);
  EXPECT_GT(m[0], 50);
  EXPECT_NEAR(m[0], m[2], 10);
  const RenderOutput policy = RenderAll(ex, Camera{});
  MaybeDump("robot_policy", policy.rgb);
}

TEST(Camera, ProjectionRoundTrips) {
  Camera cam;
  cam.width = 160;
  cam.height = 120;
  const Eigen::Vector3d p(0.05, -0.07, 0.02);
  const Eigen::Vector3d uv = ProjectToImage(cam, p);
  EXPECT_NEAR((UnprojectFromImage(cam, uv.x(), uv.y(), uv.z()) - p).norm(), 0, 1e-12);
  // The look-at target projects to the image centre.
  const Eigen::Vector3d c = ProjectToImage(cam, cam.target);
  EXPECT_NEAR(c.x(), 80, 1e-9);
  EXPECT_NEAR(c.y(), 60, 1e-9);
  // Higher world z appears higher in the image (smaller row) for this tilted camera.
  EXPECT_LT(ProjectToImage(cam, cam.target + Eigen::Vector3d(0, 0, 0.05)).y(), 60);
}

// llvmpipe draws in the calling thread unless the user chose otherwise (small frames are
// cheaper without the hand-off; bench_render measures it).
TEST(RendererTest, SoftwareRasterizerRunsInTheCallingThreadUnlessTheUserChoseOtherwise) {
  SharedRenderer();
  ASSERT_NE(std::getenv("LP_NUM_THREADS"), nullptr);
  EXPECT_EQ(std::string(std::getenv("LP_NUM_THREADS")),
            kUserLlvmpipeThreads ? kUserLlvmpipeThreadsValue : "0");
}

}  // namespace
}  // namespace mtp::sim
