// The GL renderer against the CPU renderer (itself checked against the scalar reference in
// tests/unit/render) on random scenes with tiny, huge, behind-camera, degenerate and non-finite
// Gaussians, every context platform, both output kinds, the async path and bad input.
#include <cmath>
#include <limits>
#include <condition_variable>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>

#include <splatcast/render/renderer.h>
#include <splatcast/render_gl/gl_renderer.h>
#include <splatcast/scene/camera.h>

#include "../render/scene_fixtures.h"
#include "gl_test_util.h"

namespace splatcast::render_gl {
namespace {

using splatcast::test::Compare;
using splatcast::test::RandomScene;

scene::Camera OffAxisCamera(int w, int h) {
  scene::Camera cam;
  cam.SetIntrinsicsFromFovY(w, h, 40.0f);
  cam.LookAt(Eigen::Vector3f(0.1f, -0.05f, 0.0f), Eigen::Vector3f(0, 0, 1.6f),
             Eigen::Vector3f(0, -1, 0));
  return cam;
}

render::RenderOptions Options() {
  render::RenderOptions o;
  o.background = Eigen::Vector3f(0.2f, 0.5f, 0.9f);
  return o;
}

struct CpuFrame {
  render::FrameBuffer frame;
  render::RenderStats stats;
};

CpuFrame RenderCpu(const scene::GaussianCloud& cloud, const scene::Camera& cam,
                   const render::RenderOptions& o) {
  auto cpu = render::CreateCpuRenderer({.threads = 2});
  CpuFrame f;
  EXPECT_TRUE(cpu->Render(cloud, cam, o, {.frame = &f.frame}).has_value());
  f.stats = cpu->LastStats();
  return f;
}

struct SceneCase {
  uint32_t seed;
  int count;
  int sh_degree;
  int width, height;
};

class GlVsCpu : public ::testing::TestWithParam<SceneCase> {};

TEST_P(GlVsCpu, RandomScenesMatch) {
  SPLATCAST_REQUIRE_GL(gl);
  const SceneCase p = GetParam();
  const auto cloud = RandomScene(p.seed, p.count, p.sh_degree);
  const scene::Camera cam = OffAxisCamera(p.width, p.height);
  const auto o = Options();
  render::FrameBuffer frame;
  ASSERT_TRUE(gl->Render(cloud, cam, o, {.frame = &frame}).has_value());
  const CpuFrame cpu = RenderCpu(cloud, cam, o);
  const auto color = Compare(frame.color, cpu.frame.color);
  const auto trans = Compare(frame.transmittance, cpu.frame.transmittance);
  EXPECT_GE(color.psnr, 45.0);
  EXPECT_GE(trans.psnr, 45.0);
  EXPECT_GE(color.within_one_level, 0.995);
  // Same culling: visible counts agree up to a Gaussian on a rounding edge.
  const auto& st = gl->LastStats();
  EXPECT_NEAR(double(st.visible), double(cpu.stats.visible), 2.0 + 0.002 * double(cpu.stats.visible));
  EXPECT_GT(double(st.pairs), double(cpu.stats.visible));
  EXPECT_LT(st.visible, st.gaussians);
  EXPECT_GT(st.visible, 0);
  std::printf("seed %u (%dx%d, SH %d): PSNR %.1f dB colour, %.1f dB T, %.4f%% within 1/255, "
              "visible %lld/%lld, pairs %lld/%lld (gl/cpu)\n",
              p.seed, p.width, p.height, p.sh_degree, color.psnr, trans.psnr,
              100.0 * color.within_one_level, (long long)st.visible,
              (long long)cpu.stats.visible, (long long)st.pairs, (long long)cpu.stats.pairs);
}

INSTANTIATE_TEST_SUITE_P(Scenes, GlVsCpu,
                         ::testing::Values(SceneCase{1, 1500, 0, 128, 128},
                                           SceneCase{2, 1500, 1, 97, 61},
                                           SceneCase{3, 1500, 2, 120, 90},
                                           SceneCase{4, 2500, 3, 128, 96},
                                           SceneCase{6, 400, 1, 33, 17}));

TEST(GlRenderer, RadixSortIsAStableSort) {
  SPLATCAST_REQUIRE_GL(gl);
  const Status st = gl->VerifySort();
  EXPECT_TRUE(st.has_value()) << st.error().ToString();
  // llvmpipe has no GL_KHR_shader_subgroup: the plain path is the one verified here.
  if (gl->description().find("llvmpipe") != std::string::npos) {
    EXPECT_FALSE(gl->UsesSubgroups());
  }
  // The renderer still renders after the self-test reused its buffers.
  const auto cloud = RandomScene(2, 500, 1);
  const scene::Camera cam = OffAxisCamera(40, 40);
  render::FrameBuffer frame;
  ASSERT_TRUE(gl->Render(cloud, cam, Options(), {.frame = &frame}).has_value());
  EXPECT_GE(Compare(frame.color, RenderCpu(cloud, cam, Options()).frame.color).psnr, 45.0);
}

TEST(GlRenderer, BothBlendTileSizesGiveTheCpuImage) {
  SPLATCAST_REQUIRE_GL(shared);
  const auto cloud = RandomScene(13, 2000, 3);
  const scene::Camera cam = OffAxisCamera(112, 80);
  const CpuFrame cpu = RenderCpu(cloud, cam, Options());
  int64_t pairs[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    auto r = GlRenderer::Create({.blend_tile = k == 0 ? 16 : 8});
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    render::FrameBuffer frame;
    ASSERT_TRUE((*r)->Render(cloud, cam, Options(), {.frame = &frame}).has_value());
    EXPECT_GE(Compare(frame.color, cpu.frame.color).psnr, 45.0) << "blend tile " << (k ? 8 : 16);
    EXPECT_GE(Compare(frame.transmittance, cpu.frame.transmittance).psnr, 45.0);
    pairs[k] = (*r)->LastStats().pairs;
  }
  // 16x16: the CPU's tiles, minus those the alpha >= 1/255 ellipse misses (exact: same image).
  EXPECT_LE(double(pairs[0]), double(cpu.stats.pairs) * 1.002 + 4.0);
  EXPECT_GT(double(pairs[0]), 0.5 * double(cpu.stats.pairs));
  // 8x8: more, smaller lists.
  EXPECT_GT(pairs[1], pairs[0]);
  std::printf("pairs: cpu %lld, gl 16x16 %lld, gl 8x8 %lld\n", (long long)cpu.stats.pairs,
              (long long)pairs[0], (long long)pairs[1]);
  EXPECT_FALSE(GlRenderer::Create({.blend_tile = 12}).has_value());
}

TEST(GlRenderer, EveryContextPlatformRendersTheSameImage) {
  SPLATCAST_REQUIRE_GL(shared);
  const auto cloud = RandomScene(11, 600, 2);
  const scene::Camera cam = OffAxisCamera(64, 48);
  const auto o = Options();
  const CpuFrame cpu = RenderCpu(cloud, cam, o);
  int rendered = 0;
  for (const char* platform : {"egl-device", "egl-surfaceless", "osmesa"}) {
    auto r = GlRenderer::Create({.platform = platform});
    if (!r) {
      // Each is present on the Debian build machine (Mesa 22.3); elsewhere, say which is not.
      ADD_FAILURE() << platform << ": " << r.error().ToString();
      continue;
    }
    EXPECT_EQ((*r)->platform(), platform);
    render::FrameBuffer frame;
    ASSERT_TRUE((*r)->Render(cloud, cam, o, {.frame = &frame}).has_value()) << platform;
    EXPECT_GE(Compare(frame.color, cpu.frame.color).psnr, 45.0) << platform;
    ++rendered;
  }
  EXPECT_EQ(rendered, 3);
}

TEST(GlRenderer, ImageTargetsMatchTheCpuRounding) {
  SPLATCAST_REQUIRE_GL(gl);
  const auto cloud = RandomScene(5, 1200, 3);
  const scene::Camera cam = OffAxisCamera(80, 64);
  const auto o = Options();
  auto cpu = render::CreateCpuRenderer({.threads = 2});
  for (int channels : {3, 4}) {
    core::Image a(1, 1, channels), b(1, 1, channels);
    ASSERT_TRUE(gl->Render(cloud, cam, o, {.image = &a}).has_value());
    ASSERT_TRUE(cpu->Render(cloud, cam, o, {.image = &b}).has_value());
    ASSERT_EQ(a.width, 80);
    ASSERT_EQ(a.height, 64);
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    size_t close = 0;
    for (size_t i = 0; i < a.pixels.size(); ++i) close += std::abs(int(a.pixels[i]) - int(b.pixels[i])) <= 1;
    EXPECT_GE(double(close) / double(a.pixels.size()), 0.995) << channels << " channels";
  }
}

TEST(GlRenderer, PairBuffersGrowWhenHugeGaussiansCoverEveryTile) {
  SPLATCAST_REQUIRE_GL(gl);
  // 300 large Gaussians in front of the camera: each touches most of the 1024 blend tiles, far more
  // pairs than the first guess of the pair capacity.
  scene::GaussianCloud cloud = RandomScene(21, 300, 0);
  for (size_t i = 0; i < cloud.size(); ++i) {
    cloud.pos_z[i] = 1.5f + 0.001f * float(i);
    cloud.scale_x[i] = cloud.scale_y[i] = 0.5f;
    cloud.scale_z[i] = 0.1f;
    cloud.opacity[i] = 0.05f;
  }
  const scene::Camera cam = OffAxisCamera(256, 256);
  const auto o = Options();
  render::FrameBuffer frame;
  ASSERT_TRUE(gl->Render(cloud, cam, o, {.frame = &frame}).has_value());
  const CpuFrame cpu = RenderCpu(cloud, cam, o);
  EXPECT_GT(gl->LastStats().pairs, 8 * 300 + 4096);  // beyond the first guess: it grew
  EXPECT_GE(Compare(frame.color, cpu.frame.color).psnr, 45.0);
}

TEST(GlRenderer, EmptyCloudGivesTheBackground) {
  SPLATCAST_REQUIRE_GL(gl);
  scene::GaussianCloud empty;
  render::FrameBuffer frame;
  ASSERT_TRUE(gl->Render(empty, OffAxisCamera(40, 24), Options(), {.frame = &frame}).has_value());
  for (size_t p = 0; p < frame.transmittance.size(); ++p) {
    ASSERT_EQ(frame.transmittance[p], 1.0f);
    ASSERT_FLOAT_EQ(frame.color[p * 3 + 2], 0.9f);
  }
}

TEST(GlRenderer, NonFiniteGaussiansAreSkippedAndCounted) {
  SPLATCAST_REQUIRE_GL(gl);
  auto cloud = RandomScene(8, 800, 1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cloud.pos_x[3] = nan;
  cloud.scale_y[10] = std::numeric_limits<float>::infinity();
  cloud.opacity[20] = nan;
  cloud.Sh(30, 0, 1) = nan;  // caught in the SH colour, if it survives culling
  const scene::Camera cam = OffAxisCamera(64, 64);
  render::FrameBuffer frame;
  ASSERT_TRUE(gl->Render(cloud, cam, Options(), {.frame = &frame}).has_value());
  const CpuFrame cpu = RenderCpu(cloud, cam, Options());
  EXPECT_GE(gl->LastStats().dropped_non_finite, 3);
  EXPECT_EQ(gl->LastStats().dropped_non_finite, cpu.stats.dropped_non_finite);
  for (float x : frame.color) ASSERT_TRUE(std::isfinite(x));
  EXPECT_GE(Compare(frame.color, cpu.frame.color).psnr, 45.0);
}

TEST(GlRenderer, SubmitThenCollectEqualsRender) {
  SPLATCAST_REQUIRE_GL(gl);
  const auto cloud = RandomScene(9, 700, 1);
  const scene::Camera cam = OffAxisCamera(48, 48);
  render::FrameBuffer a, b;
  ASSERT_TRUE(gl->Render(cloud, cam, Options(), {.frame = &a}).has_value());
  ASSERT_TRUE(gl->SubmitCloud(cloud, cam, Options(), {.frame = &b}).has_value());
  EXPECT_TRUE(b.color.empty());  // nothing written before Collect
  ASSERT_TRUE(gl->Collect().has_value());
  EXPECT_EQ(a.color, b.color);
  EXPECT_EQ(a.transmittance, b.transmittance);
  EXPECT_FALSE(gl->Collect().has_value());  // nothing in flight any more
}

TEST(GlRenderer, BadInputFailsWithAClearError) {
  SPLATCAST_REQUIRE_GL(gl);
  const auto cloud = RandomScene(1, 10, 0);
  render::FrameBuffer frame;
  scene::Camera cam = OffAxisCamera(32, 32);
  EXPECT_FALSE(gl->Render(cloud, cam, Options(), {}).has_value());
  cam.width = 0;
  auto st = gl->Render(cloud, cam, Options(), {.frame = &frame});
  ASSERT_FALSE(st.has_value());
  EXPECT_NE(st.error().message.find("0x32"), std::string::npos) << st.error().message;
  auto broken = cloud;
  broken.opacity.pop_back();
  EXPECT_FALSE(gl->Render(broken, OffAxisCamera(32, 32), Options(), {.frame = &frame}).has_value());
  // The renderer still works afterwards.
  EXPECT_TRUE(gl->Render(cloud, OffAxisCamera(32, 32), Options(), {.frame = &frame}).has_value());
  // More Gaussians than one storage buffer can address is refused up front with the sizes,
  // not rendered wrongly (checked where that is small enough to allocate here: llvmpipe's
  // 128 MiB gives 684k Gaussians at SH 3).
  const int64_t limit = gl->MaxGaussians(3);
  EXPECT_GT(limit, 100000);
  if (limit < 1000000) {
    scene::GaussianCloud big;
    big.Resize(size_t(limit) + 1, 3);
    auto too_big = gl->Render(big, OffAxisCamera(32, 32), Options(), {.frame = &frame});
    ASSERT_FALSE(too_big.has_value());
    EXPECT_EQ(too_big.error().code, ErrorCode::kUnavailable);
    EXPECT_NE(too_big.error().message.find("MiB"), std::string::npos) << too_big.error().message;
  }
  auto unknown = GlRenderer::Create({.platform = "vulkan"});
  ASSERT_FALSE(unknown.has_value());
  EXPECT_EQ(unknown.error().code, ErrorCode::kInvalidArgument);
}

TEST(GlRenderer, CreatedOnOneThreadRenderedOnAnother) {
  SPLATCAST_REQUIRE_GL(shared);
  auto r = GlRenderer::Create();
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  const auto cloud = RandomScene(12, 300, 0);
  const scene::Camera cam = OffAxisCamera(32, 32);
  render::FrameBuffer here, there;
  ASSERT_TRUE((*r)->Render(cloud, cam, Options(), {.frame = &here}).has_value());
  // The worker stays alive while the first thread renders again: its call must have released
  // the context (a thread that exits would release it anyway).
  Status st;
  std::mutex m;
  std::condition_variable cv;
  bool rendered = false, finish = false;
  std::thread worker([&] {
    st = (*r)->Render(cloud, cam, Options(), {.frame = &there});
    std::unique_lock lock(m);
    rendered = true;
    cv.notify_all();
    cv.wait(lock, [&] { return finish; });
  });
  {
    std::unique_lock lock(m);
    cv.wait(lock, [&] { return rendered; });
  }
  ASSERT_TRUE(st.has_value()) << st.error().ToString();
  EXPECT_EQ(here.color, there.color);
  render::FrameBuffer again;
  EXPECT_TRUE((*r)->Render(cloud, cam, Options(), {.frame = &again}).has_value());
  EXPECT_EQ(here.color, again.color);
  r->reset();  // destroyed on the first thread while the worker still lives
  {
    std::lock_guard lock(m);
    finish = true;
  }
  cv.notify_all();
  worker.join();
}

TEST(BackendSelection, NamesAndFallback) {
  auto cpu = CreateRenderer("cpu", {.threads = 1});
  ASSERT_TRUE(cpu.has_value());
  EXPECT_EQ(cpu->name, "cpu");
  EXPECT_EQ(cpu->gl, nullptr);
  EXPECT_TRUE(cpu->fallback_reason.empty());
  auto bogus = CreateRenderer("vulkan");
  ASSERT_FALSE(bogus.has_value());
  EXPECT_EQ(bogus.error().code, ErrorCode::kInvalidArgument);
  // A platform that cannot exist makes "gl" fail and "auto" fall back, saying why.
  auto gl_bad = CreateRenderer("gl", {}, {.platform = "egl-device", .device = 99});
  ASSERT_FALSE(gl_bad.has_value());
  EXPECT_EQ(gl_bad.error().code, ErrorCode::kUnavailable);
  auto fallback = CreateRenderer("auto", {.threads = 1}, {.platform = "egl-device", .device = 99});
  ASSERT_TRUE(fallback.has_value());
  EXPECT_EQ(fallback->name, "cpu");
  EXPECT_NE(fallback->fallback_reason.find("device 99"), std::string::npos) << fallback->fallback_reason;
  auto again = CreateRenderer("auto", {.threads = 1}, {.platform = "egl-device", .device = 99});
  ASSERT_TRUE(again.has_value());  // the remembered probe: same renderer, same reason
  EXPECT_EQ(again->name, "cpu");
  EXPECT_EQ(again->fallback_reason, fallback->fallback_reason);
  SPLATCAST_REQUIRE_GL(gl);
  auto forced = CreateRenderer("gl");
  ASSERT_TRUE(forced.has_value()) << forced.error().ToString();
  EXPECT_EQ(forced->name, "gl");
  ASSERT_NE(forced->gl, nullptr);
  EXPECT_EQ(forced->renderer.get(), static_cast<render::Renderer*>(forced->gl));
  auto chosen = CreateRenderer("auto", {.threads = 1});
  ASSERT_TRUE(chosen.has_value());
  if (forced->gl->IsSoftware()) {  // llvmpipe here: auto keeps the faster CPU renderer, says why
    EXPECT_EQ(chosen->name, "cpu");
    EXPECT_NE(chosen->fallback_reason.find("software"), std::string::npos) << chosen->fallback_reason;
  } else {
    EXPECT_EQ(chosen->name, "gl");
    EXPECT_TRUE(chosen->fallback_reason.empty());
  }
  auto osmesa = GlRenderer::Create({.platform = "osmesa"});
  ASSERT_TRUE(osmesa.has_value()) << osmesa.error().ToString();
  EXPECT_TRUE((*osmesa)->IsSoftware());
}

}  // namespace
}  // namespace splatcast::render_gl
