// The procedural demo avatar (synth) posed through FLAME: GL vs CPU from several viewpoints,
// once with the CPU binding's world Gaussians uploaded (Render) and once with the binding on the
// GPU from the posed vertices only (SetAvatar + RenderAvatar).
#include <gtest/gtest.h>

#include <splatcast/avatar/animated_avatar.h>
#include <splatcast/avatar/avatar.h>
#include <splatcast/flame/model.h>
#include <splatcast/render/renderer.h>
#include <splatcast/render_gl/gl_renderer.h>
#include <splatcast/synth/avatar.h>
#include <splatcast/synth/head_model.h>

#include "../render/scene_fixtures.h"
#include "gl_test_util.h"

namespace splatcast::render_gl {
namespace {

class GlAvatarTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const synth::HeadModel head = synth::GenerateHeadModel({.seed = 3});
    auto model = flame::FlameModelFromArrays(synth::HeadModelToArrays(head));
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
  // Jaw open, so that teeth and the mouth interior are visible. mesh_only: FLAME without the
  // CPU binding (AnimatedAvatar::PoseMesh), what the GPU-bound path needs.
  static void Pose(float amount, bool mesh_only = false) {
    std::vector<float> expr(size_t(model_->NumExpr()), 0.0f);
    expr[0] = amount;
    expr[1] = -0.5f * amount;
    std::vector<float> pose(15, 0.0f);
    pose[6] = 0.25f * amount;
    const std::vector<float> translation = {0, 0, 0};
    ASSERT_TRUE((mesh_only ? animated_->PoseMesh(expr, pose, translation)
                           : animated_->SetFrame(expr, pose, translation))
                    .has_value());
  }
  static scene::Camera View(int view) {
    scene::OrbitCamera orbit;
    orbit.yaw_degrees = 70.0f * float(view) - 35.0f;
    orbit.pitch_degrees = view % 2 ? 15.0f : -10.0f;
    orbit.radius = view == 2 ? 0.35f : 0.7f;  // one close-up
    orbit.width = 80;
    orbit.height = 96;
    return orbit.ToCamera();
  }
  static inline std::shared_ptr<flame::FlameModel> model_;
  static inline std::unique_ptr<avatar::AnimatedAvatar> animated_;
};

TEST_F(GlAvatarTest, WorldCloudMatchesCpuFromFourViewpoints) {
  SPLATCAST_REQUIRE_GL(gl);
  ASSERT_TRUE(animated_);
  Pose(1.0f);
  auto cpu = render::CreateCpuRenderer({.threads = 2});
  const render::RenderOptions options;  // white background, as the GaussianAvatars viewer
  for (int view = 0; view < 4; ++view) {
    const scene::Camera cam = View(view);
    render::FrameBuffer a, b;
    ASSERT_TRUE(gl->Render(animated_->cloud(), cam, options, {.frame = &a}).has_value());
    ASSERT_TRUE(cpu->Render(animated_->cloud(), cam, options, {.frame = &b}).has_value());
    const auto agree = splatcast::test::Compare(a.color, b.color);
    EXPECT_GE(agree.psnr, 45.0) << "view " << view;
    size_t covered = 0;
    for (float t : b.transmittance) covered += t < 0.5f;
    EXPECT_GT(covered, b.transmittance.size() / 10) << "view " << view;  // not an empty frame
    std::printf("view %d: PSNR %.1f dB, %.4f%% within 1/255\n", view, agree.psnr,
                100.0 * agree.within_one_level);
  }
}

TEST_F(GlAvatarTest, GpuBindingMatchesCpuBinding) {
  SPLATCAST_REQUIRE_GL(gl);
  ASSERT_TRUE(animated_);
  const auto& faces = model_->faces;
  ASSERT_TRUE(gl->SetAvatar(animated_->avatar(),
                            std::span<const int32_t>(faces.data(), size_t(faces.size())),
                            model_->NumVertices())
                  .has_value());
  auto cpu = render::CreateCpuRenderer({.threads = 2});
  const render::RenderOptions options;
  for (float amount : {0.0f, 1.0f}) {  // two poses: the per-frame upload really re-poses
    for (int view : {0, 3}) {
      const scene::Camera cam = View(view);
      render::FrameBuffer a, b;
      // GL: FLAME only, binding on the GPU; CPU: FLAME + CPU binding of the same pose.
      Pose(amount, /*mesh_only=*/true);
      ASSERT_TRUE(gl->RenderAvatar(animated_->vertices(), cam, options, {.frame = &a}).has_value());
      Pose(amount);
      ASSERT_TRUE(cpu->Render(animated_->cloud(), cam, options, {.frame = &b}).has_value());
      const auto agree = splatcast::test::Compare(a.color, b.color);
      EXPECT_GE(agree.psnr, 45.0) << "pose " << amount << " view " << view;
      EXPECT_EQ(gl->LastStats().gaussians, int64_t(animated_->cloud().size()));
      std::printf("GPU binding, pose %.0f view %d: PSNR %.1f dB, %.4f%% within 1/255\n", amount,
                  view, agree.psnr, 100.0 * agree.within_one_level);
    }
  }
  // Wrong inputs name the problem.
  std::vector<float> short_vertices(10, 0.0f);
  auto st = gl->RenderAvatar(short_vertices, View(0), options, {.image = nullptr});
  EXPECT_FALSE(st.has_value());
  std::vector<float> nan_vertices(animated_->vertices().begin(), animated_->vertices().end());
  nan_vertices[5] = std::numeric_limits<float>::quiet_NaN();
  render::FrameBuffer f;
  st = gl->RenderAvatar(nan_vertices, View(0), options, {.frame = &f});
  ASSERT_FALSE(st.has_value());
  EXPECT_NE(st.error().message.find("NaN"), std::string::npos);
  std::vector<int32_t> bad_faces(faces.data(), faces.data() + faces.size());
  bad_faces[7] = model_->NumVertices();
  EXPECT_FALSE(gl->SetAvatar(animated_->avatar(), bad_faces, model_->NumVertices()).has_value());
}

TEST(GlAvatarErrors, RenderAvatarBeforeSetAvatar) {
  auto r = GlRenderer::Create();
  if (!r) GTEST_SKIP() << "no OpenGL 4.5 context: " << r.error().ToString();
  render::FrameBuffer f;
  std::vector<float> v(9, 0.0f);
  auto st = (*r)->RenderAvatar(v, scene::OrbitCamera{}.ToCamera(), {}, {.frame = &f});
  ASSERT_FALSE(st.has_value());
  EXPECT_NE(st.error().message.find("SetAvatar"), std::string::npos);
}

}  // namespace
}  // namespace splatcast::render_gl
