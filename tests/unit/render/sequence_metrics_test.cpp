// RenderStability: ISI / ITF of a rendered animation, against the per-pair image metrics computed
// here from independently rendered frames, and the behaviour the metrics must show.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include <splatcast/image/metrics.h>
#include <splatcast/render/renderer.h>
#include <splatcast/render/sequence_metrics.h>
#include <splatcast/scene/camera.h>

#include "scene_fixtures.h"

namespace splatcast::render {
namespace {

scene::Camera Front(int w, int h) {
  scene::Camera cam;
  cam.SetIntrinsicsFromFovY(w, h, 40.0f);
  cam.LookAt(Eigen::Vector3f::Zero(), Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0, -1, 0));
  return cam;
}

// A random scene whose Gaussians drift sideways by `speed` metres per frame.
struct Drift {
  scene::GaussianCloud base, moved;
  float speed;
  Result<const scene::GaussianCloud*> operator()(int t) {
    moved = base;
    for (auto& x : moved.pos_x) x += speed * float(t);
    return &moved;
  }
};

TEST(RenderStability, MatchesPairwiseMetricsOfTheFrames) {
  const scene::Camera cam = Front(64, 48);
  auto renderer = CreateCpuRenderer({.threads = 2});
  Drift drift{test::RandomScene(5, 800, 1), {}, 0.004f};
  auto st = RenderStability(*renderer, cam, {}, 6, std::ref(drift));
  ASSERT_TRUE(st.has_value()) << st.error().ToString();
  EXPECT_EQ(st->frames, 6);
  // The same frames rendered one by one, scored pair by pair.
  std::vector<core::Image> frames(6);
  for (int t = 0; t < 6; ++t) {
    ASSERT_TRUE(renderer->Render(**drift(t), cam, {}, {.image = &frames[size_t(t)]}).has_value());
  }
  double ssim = 0, psnr = 0;
  for (int t = 0; t + 1 < 6; ++t) {
    ssim += *image::Ssim(frames[size_t(t)], frames[size_t(t) + 1]);
    psnr += *image::Psnr(frames[size_t(t)], frames[size_t(t) + 1]);
  }
  EXPECT_NEAR(st->isi, ssim / 5, 1e-12);
  EXPECT_NEAR(st->itf, psnr / 5, 1e-9);
  EXPECT_EQ(st->identical_pairs, 0);
  EXPECT_LT(st->isi, 0.999);  // the frames really differ
  EXPECT_GT(st->render_ms, 0.0);
}

TEST(RenderStability, StillIsPerfectAndFasterMotionScoresLower) {
  const scene::Camera cam = Front(48, 48);
  auto renderer = CreateCpuRenderer({.threads = 2});
  Drift still{test::RandomScene(6, 600, 0), {}, 0.0f};
  auto s0 = RenderStability(*renderer, cam, {}, 4, std::ref(still));
  ASSERT_TRUE(s0.has_value());
  EXPECT_DOUBLE_EQ(s0->isi, 1.0);
  // Identical pairs are excluded from ITF and counted; all identical is a still image: +inf.
  EXPECT_EQ(s0->identical_pairs, 3);
  EXPECT_TRUE(std::isinf(s0->itf));
  Drift slow{still.base, {}, 0.002f}, fast{still.base, {}, 0.01f};
  auto s1 = RenderStability(*renderer, cam, {}, 4, std::ref(slow));
  auto s2 = RenderStability(*renderer, cam, {}, 4, std::ref(fast));
  ASSERT_TRUE(s1.has_value() && s2.has_value());
  EXPECT_GT(s1->isi, s2->isi);
  EXPECT_GT(s1->itf, s2->itf);
  EXPECT_TRUE(std::isfinite(s1->itf));
  EXPECT_EQ(s1->identical_pairs, 0);
}

TEST(RenderStability, BadInputIsAnError) {
  auto renderer = CreateCpuRenderer({.threads = 1});
  const scene::GaussianCloud empty;
  auto ok_pose = [&](int) -> Result<const scene::GaussianCloud*> { return &empty; };
  EXPECT_FALSE(RenderStability(*renderer, Front(32, 32), {}, 1, ok_pose).has_value());
  EXPECT_FALSE(RenderStability(*renderer, Front(8, 32), {}, 3, ok_pose).has_value());
  auto failing = [&](int t) -> Result<const scene::GaussianCloud*> {
    if (t == 2) return Unexpected(ErrorCode::kInvalidArgument, "no such frame");
    return &empty;
  };
  auto st = RenderStability(*renderer, Front(32, 32), {}, 5, failing);
  ASSERT_FALSE(st.has_value());
  EXPECT_NE(st.error().message.find("frame 2"), std::string::npos) << st.error().message;
}

}  // namespace
}  // namespace splatcast::render
