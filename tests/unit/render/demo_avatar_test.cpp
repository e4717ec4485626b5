// The fast renderer against the reference renderer on the procedural demo avatar (synth), posed
// through FLAME and the GaussianAvatars binding, from 8 viewpoints around the head.
#include <gtest/gtest.h>

#include <splatcast/avatar/animated_avatar.h>
#include <splatcast/avatar/avatar.h>
#include <splatcast/flame/model.h>
#include <splatcast/render/renderer.h>
#include <splatcast/synth/avatar.h>
#include <splatcast/synth/head_model.h>

#include "reference_renderer.h"
#include "scene_fixtures.h"

namespace splatcast::render {
namespace {

class DemoAvatarTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const synth::HeadModel head = synth::GenerateHeadModel({.seed = 3});
    formats::ArrayFile arrays = synth::HeadModelToArrays(head);
    auto model = flame::FlameModelFromArrays(arrays);  // appends the teeth
    ASSERT_TRUE(model.has_value()) << model.error().ToString();
    model_ = std::make_shared<flame::FlameModel>(std::move(*model));
    auto demo = synth::GenerateAvatar(*model_, {.num_gaussians = 4000, .seed = 1, .num_frames = 1});
    ASSERT_TRUE(demo.has_value()) << demo.error().ToString();
    auto av = avatar::Avatar::FromGaussianPly(demo->gaussians, model_->NumFaces(), "demo");
    ASSERT_TRUE(av.has_value()) << av.error().ToString();
    auto anim = avatar::AnimatedAvatar::Create(std::move(*av), model_);
    ASSERT_TRUE(anim.has_value()) << anim.error().ToString();
    animated_ = std::move(*anim);
  }
  static void TearDownTestSuite() {
    animated_.reset();
    model_.reset();
  }
  static inline std::shared_ptr<flame::FlameModel> model_;
  static inline std::unique_ptr<avatar::AnimatedAvatar> animated_;
};

TEST_F(DemoAvatarTest, FastMatchesReferenceFromEightViewpoints) {
  ASSERT_TRUE(animated_);
  // An expression with the jaw open, so that teeth and mouth interior are visible.
  std::vector<float> expr(size_t(model_->NumExpr()), 0.0f);
  expr[0] = 1.0f;
  expr[1] = -0.5f;
  std::vector<float> pose(15, 0.0f);
  pose[6] = 0.25f;  // jaw
  const std::vector<float> translation = {0, 0, 0};
  ASSERT_TRUE(animated_->SetFrame(expr, pose, translation).has_value());
  const scene::GaussianCloud& cloud = animated_->cloud();
  auto renderer = CreateCpuRenderer({.threads = 2});
  auto avx2 = CreateCpuRenderer({.threads = 2, .simd = CpuSimd::kAvx2});
  auto full = CreateCpuRenderer({.threads = 2, .alpha_cull = false});
  for (int view = 0; view < 8; ++view) {
    scene::OrbitCamera orbit;
    orbit.yaw_degrees = 45.0f * float(view);
    orbit.pitch_degrees = view % 2 ? 15.0f : -10.0f;
    orbit.radius = view == 3 ? 0.35f : 0.7f;  // one close-up
    orbit.width = 80;
    orbit.height = 96;
    const scene::Camera cam = orbit.ToCamera();
    RenderOptions options;  // white background, as the GaussianAvatars viewer
    FrameBuffer frame;
    ASSERT_TRUE(renderer->Render(cloud, cam, options, {.frame = &frame}).has_value());
    const auto ref = test::RenderReference(cloud, cam, options.background);
    const auto agree = test::Compare(frame.color, ref.color);
    EXPECT_GE(agree.psnr, 60.0) << "view " << view;
    EXPECT_GE(agree.within_one_level, 0.999) << "view " << view;
    // The head covers a good part of the image: not a test of an empty frame.
    size_t covered = 0;
    for (float t : ref.transmittance) covered += t < 0.5f;
    EXPECT_GT(covered, ref.transmittance.size() / 10) << "view " << view;
    // The AVX2 path (when the default is AVX-512) and the exactness of the alpha cull.
    FrameBuffer other, unculled;
    ASSERT_TRUE(avx2->Render(cloud, cam, options, {.frame = &other}).has_value());
    const auto agree2 = test::Compare(other.color, ref.color);
    EXPECT_GE(agree2.psnr, 60.0) << "view " << view;
    EXPECT_GE(agree2.within_one_level, 0.999) << "view " << view;
    ASSERT_TRUE(full->Render(cloud, cam, options, {.frame = &unculled}).has_value());
    EXPECT_TRUE(unculled.color == frame.color) << "view " << view;
    EXPECT_TRUE(unculled.transmittance == frame.transmittance) << "view " << view;
    std::printf("view %d: PSNR %.1f dB, %.4f%% within 1/255, %zu%% covered\n", view, agree.psnr,
                100.0 * agree.within_one_level, covered * 100 / ref.transmittance.size());
  }
}

}  // namespace
}  // namespace splatcast::render
