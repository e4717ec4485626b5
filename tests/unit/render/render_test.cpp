#include <cmath>
#include <cstdlib>
#include <new>
#include <atomic>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include <splatcast/render/renderer.h>
#include <splatcast/scene/camera.h>

#include "reference_renderer.h"
#include "scene_fixtures.h"

namespace splatcast::render {
namespace {

using test::Compare;
using test::RandomScene;
using test::RenderReference;

scene::Camera FrontCamera(int w, int h, float fovy = 40.0f) {
  scene::Camera cam;
  cam.SetIntrinsicsFromFovY(w, h, fovy);
  cam.LookAt(Eigen::Vector3f::Zero(), Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0, -1, 0));
  return cam;
}

struct SceneCase {
  uint32_t seed;
  int count;
  int sh_degree;
  int width, height;
  CpuSimd simd;
};

// True when this machine runs the requested path itself (not a fallback).
bool Supported(CpuSimd simd) {
  const std::string_view best = CpuSimdPath();
  if (simd == CpuSimd::kAvx512) return best == "avx512";
  if (simd == CpuSimd::kAvx2) return best == "avx512" || best == "avx2";
  return true;
}

const char* PathName(CpuSimd simd) {
  return simd == CpuSimd::kAvx512 ? "avx512" : simd == CpuSimd::kAvx2 ? "avx2" : "scalar";
}

class FastVsReference : public ::testing::TestWithParam<SceneCase> {};

TEST_P(FastVsReference, MatchesReferenceOnRandomScenes) {
  const SceneCase p = GetParam();
  if (!Supported(p.simd)) GTEST_SKIP() << PathName(p.simd) << " not available on this CPU";
  const auto cloud = RandomScene(p.seed, p.count, p.sh_degree);
  // A camera slightly off-axis so that SH directions and EWA clamps vary.
  scene::Camera cam = FrontCamera(p.width, p.height);
  cam.LookAt(Eigen::Vector3f(0.1f, -0.05f, 0.0f), Eigen::Vector3f(0, 0, 1.6f),
             Eigen::Vector3f(0, -1, 0));
  RenderOptions options;
  options.background = Eigen::Vector3f(0.2f, 0.5f, 0.9f);
  auto renderer = CreateCpuRenderer({.threads = 2, .simd = p.simd});
  FrameBuffer frame;
  ASSERT_TRUE(renderer->Render(cloud, cam, options, {.frame = &frame}).has_value());
  EXPECT_EQ(renderer->Name(), std::string("cpu-") + PathName(p.simd));
  const auto ref = RenderReference(cloud, cam, options.background);
  const auto agree = Compare(frame.color, ref.color);
  EXPECT_GE(agree.psnr, 60.0);
  EXPECT_GE(agree.within_one_level, 0.999);
  const auto t_agree = Compare(frame.transmittance, ref.transmittance);
  EXPECT_GE(t_agree.psnr, 60.0);
  // The scene must exercise culling, blending and early termination for this to mean anything.
  const auto& st = renderer->LastStats();
  EXPECT_LT(st.visible, st.gaussians);
  EXPECT_GT(st.visible, st.gaussians / 4);
  size_t stopped = 0;
  for (float t : ref.transmittance) stopped += (t < 0.01f);
  EXPECT_GT(stopped, 0u);
  RecordProperty("psnr", std::to_string(agree.psnr));
  std::printf("%s seed %u: PSNR %.1f dB, %.4f%% within 1/255, max |d| %.4f, visible %lld pairs %lld\n",
              PathName(p.simd), p.seed, agree.psnr, 100.0 * agree.within_one_level, agree.max_abs,
              (long long)st.visible, (long long)st.pairs);
}

std::vector<SceneCase> AllPaths(std::vector<SceneCase> cases) {
  std::vector<SceneCase> out;
  for (CpuSimd simd : {CpuSimd::kAvx512, CpuSimd::kAvx2, CpuSimd::kScalar})
    for (SceneCase c : cases) {
      c.simd = simd;
      out.push_back(c);
    }
  return out;
}

INSTANTIATE_TEST_SUITE_P(
    Scenes, FastVsReference,
    ::testing::ValuesIn(AllPaths({SceneCase{1, 1500, 0, 128, 128, {}},
                                  SceneCase{2, 1500, 1, 97, 61, {}},
                                  SceneCase{3, 1500, 2, 120, 90, {}},
                                  SceneCase{4, 2500, 3, 128, 96, {}},
                                  SceneCase{5, 1500, 3, 100, 100, {}},
                                  SceneCase{6, 400, 1, 33, 17, {}}})));

// Needles and discs: strongly anisotropic Gaussians (up to 1000:1, so conics far from round),
// sizes from sub-pixel to larger than the image, and opacities just above 1/255 (where the
// alpha >= 1/255 ellipse is tiny) up to 1. The hardest case for the alpha-cull margins.
scene::GaussianCloud NeedleScene(uint32_t seed, int count) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uni(0.0f, 1.0f);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  scene::GaussianCloud c;
  c.Resize(size_t(count), 0);
  const float opacities[] = {1.0f / 255.0f * 1.0001f, 1.0f / 255.0f * 1.05f, 0.02f, 0.5f,
                             0.999f, 1.0f};
  for (int i = 0; i < count; ++i) {
    c.pos_x[i] = normal(rng) * 0.3f;
    c.pos_y[i] = normal(rng) * 0.3f;
    c.pos_z[i] = 0.5f + uni(rng) * 2.0f;
    const float big = std::exp(-6.0f + 5.0f * uni(rng));
    c.scale_x[i] = big;
    c.scale_y[i] = big * std::exp(-7.0f * uni(rng));
    c.scale_z[i] = big * std::exp(-7.0f * uni(rng));
    float q[4] = {normal(rng), normal(rng), normal(rng), normal(rng)};
    const float qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) + 1e-12f;
    c.rot_w[i] = q[0] / qn;
    c.rot_x[i] = q[1] / qn;
    c.rot_y[i] = q[2] / qn;
    c.rot_z[i] = q[3] / qn;
    c.opacity[i] = opacities[i % 6];
    for (int ch = 0; ch < 3; ++ch) c.Sh(size_t(i), 0, ch) = 1.5f * normal(rng);
  }
  return c;
}

// The alpha cull (opacity-aware boxes for the tile lists, row chords of the alpha >= 1/255
// ellipse inside a tile) may only drop pairs that the reference skips anyway, so the image must
// be bit-identical to evaluating every pixel of every tile of the 3-sigma rectangles, on every
// SIMD path, while doing far fewer evaluations.
TEST(RenderCulling, AlphaCullIsExact) {
  struct Scene {
    const char* name;
    scene::GaussianCloud cloud;
    int min_saving;  // the cull must cut evaluations at least by this factor
  };
  std::vector<Scene> scenes;
  scenes.push_back({"random", RandomScene(31, 3000, 3), 1});  // mostly opaque: early stops
  scenes.push_back({"needles", NeedleScene(32, 3000), 4});
  scenes.push_back({"needles2", NeedleScene(33, 1500), 4});
  scene::Camera cam = FrontCamera(150, 110);
  cam.LookAt(Eigen::Vector3f(0.05f, 0.02f, 0.0f), Eigen::Vector3f(0, 0, 1.5f),
             Eigen::Vector3f(0, -1, 0));
  RenderOptions options;
  options.background = Eigen::Vector3f(0.1f, 0.7f, 0.4f);
  for (CpuSimd simd : {CpuSimd::kAvx512, CpuSimd::kAvx2, CpuSimd::kScalar}) {
    if (!Supported(simd)) continue;
    auto culled = CreateCpuRenderer({.threads = 2, .simd = simd});
    auto full = CreateCpuRenderer({.threads = 2, .simd = simd, .alpha_cull = false});
    for (const Scene& sc : scenes) {
      FrameBuffer a, b;
      ASSERT_TRUE(culled->Render(sc.cloud, cam, options, {.frame = &a}).has_value());
      ASSERT_TRUE(full->Render(sc.cloud, cam, options, {.frame = &b}).has_value());
      EXPECT_TRUE(a.color == b.color) << PathName(simd) << " " << sc.name;
      EXPECT_TRUE(a.transmittance == b.transmittance) << PathName(simd) << " " << sc.name;
      const auto& sa = culled->LastStats();
      const auto& sb = full->LastStats();
      EXPECT_LT(sa.pairs, sb.pairs) << sc.name;
      EXPECT_LT(sa.evaluations * sc.min_saving, sb.evaluations) << sc.name;
      std::printf("%s %s: pairs %lld vs %lld, evaluations %lld vs %lld\n", PathName(simd),
                  sc.name, (long long)sa.pairs, (long long)sb.pairs, (long long)sa.evaluations,
                  (long long)sb.evaluations);
    }
  }
}

// The three paths agree with each other closely (they differ only by exp and FMA rounding).
TEST(RenderCulling, SimdPathsAgree) {
  const auto cloud = NeedleScene(34, 2000);
  const scene::Camera cam = FrontCamera(128, 128);
  FrameBuffer scalar;
  auto reference_path = CreateCpuRenderer({.simd = CpuSimd::kScalar});
  ASSERT_TRUE(reference_path->Render(cloud, cam, {}, {.frame = &scalar}).has_value());
  for (CpuSimd simd : {CpuSimd::kAvx512, CpuSimd::kAvx2}) {
    if (!Supported(simd)) continue;
    FrameBuffer f;
    auto renderer = CreateCpuRenderer({.simd = simd});
    ASSERT_TRUE(renderer->Render(cloud, cam, {}, {.frame = &f}).has_value());
    const auto agree = Compare(f.color, scalar.color);
    EXPECT_GE(agree.psnr, 80.0) << PathName(simd);
    EXPECT_GE(agree.within_one_level, 0.9999) << PathName(simd);
  }
}

// One isotropic Gaussian straight ahead: Sigma2D = (f s / z)^2 I + 0.3 I, so the image is
// o * exp(-d^2 / (2 sigma^2)) * colour over a black background, peak min(0.99, o) * colour.
TEST(RenderAnalytic, IsotropicGaussianProfileAndPeak) {
  const int w = 64, h = 64;
  scene::Camera cam = FrontCamera(w, h, 30.0f);
  scene::GaussianCloud c;
  c.Resize(1, 0);
  const float z = 2.0f, s = 0.02f, o = 0.8f;
  c.pos_z[0] = z;
  c.scale_x[0] = c.scale_y[0] = c.scale_z[0] = s;
  c.opacity[0] = o;
  const float dc = 1.0f;  // colour = C0 * dc + 0.5
  c.Sh(0, 0, 0) = c.Sh(0, 0, 1) = c.Sh(0, 0, 2) = dc;
  const float colour = 0.28209479177387814f * dc + 0.5f;
  RenderOptions options;
  options.background = Eigen::Vector3f::Zero();
  auto renderer = CreateCpuRenderer();
  FrameBuffer f;
  ASSERT_TRUE(renderer->Render(c, cam, options, {.frame = &f}).has_value());
  // The mean projects to u = W/2 - 0.5 in integer-pixel coordinates: between pixels 31 and 32.
  const double sigma2 = std::pow(cam.fx * s / z, 2) + 0.3;
  const double u0 = w / 2.0 - 0.5;
  double peak = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double d2 = (x - u0) * (x - u0) + (y - u0) * (y - u0);
      double a = std::min(0.99, o * std::exp(-0.5 * d2 / sigma2));
      if (a < 1.0 / 255) a = 0;
      const double expect = a * colour;
      // radius = ceil(3 sqrt(sigma2)) covers whole tiles, so nothing is truncated here.
      EXPECT_NEAR(f.color[(size_t(y) * w + x) * 3 + 1], expect, 2e-5) << x << "," << y;
      EXPECT_NEAR(f.transmittance[size_t(y) * w + x], 1.0 - a, 2e-5);
      peak = std::max(peak, double(f.color[(size_t(y) * w + x) * 3]));
    }
  EXPECT_NEAR(peak, o * std::exp(-0.5 * 0.5 / sigma2) * colour, 2e-5);
  // Centred exactly on a pixel the peak is o * colour.
  cam.cx += 0.5f;
  cam.cy += 0.5f;
  ASSERT_TRUE(renderer->Render(c, cam, options, {.frame = &f}).has_value());
  EXPECT_NEAR(f.color[(size_t(32) * w + 32) * 3], o * colour, 1e-5);
}

// Two large flat Gaussians in front of each other at the image centre:
// out = c1 a1 + c2 a2 (1 - a1) + (1 - a1)(1 - a2) bg.
TEST(RenderAnalytic, OpacityAndBackgroundCompose) {
  scene::Camera cam = FrontCamera(32, 32, 30.0f);
  cam.cx += 0.5f;  // pixel (16, 16) exactly on the optical axis
  cam.cy += 0.5f;
  scene::GaussianCloud c;
  c.Resize(2, 0);
  const float a1 = 0.6f, a2 = 0.7f;
  c.pos_z = {1.0f, 1.5f};
  for (int i = 0; i < 2; ++i) c.scale_x[i] = c.scale_y[i] = c.scale_z[i] = 0.5f;
  c.opacity = {a1, a2};
  // Colours (0.9, 0.1, 0.5) and (0.2, 0.8, 0.3) through the DC term.
  const float c1[3] = {0.9f, 0.1f, 0.5f}, c2[3] = {0.2f, 0.8f, 0.3f};
  for (int ch = 0; ch < 3; ++ch) {
    c.Sh(0, 0, ch) = (c1[ch] - 0.5f) / 0.28209479177387814f;
    c.Sh(1, 0, ch) = (c2[ch] - 0.5f) / 0.28209479177387814f;
  }
  RenderOptions options;
  options.background = Eigen::Vector3f(0.3f, 0.6f, 1.0f);
  auto renderer = CreateCpuRenderer();
  FrameBuffer f;
  // Listed far-first: the depth sort must put the near one in front.
  std::swap(c.pos_z[0], c.pos_z[1]);
  std::swap(c.opacity[0], c.opacity[1]);
  for (int ch = 0; ch < 3; ++ch) std::swap(c.Sh(0, 0, ch), c.Sh(1, 0, ch));
  ASSERT_TRUE(renderer->Render(c, cam, options, {.frame = &f}).has_value());
  const size_t p = size_t(16) * 32 + 16;
  for (int ch = 0; ch < 3; ++ch) {
    const float expect = c1[ch] * a1 + c2[ch] * a2 * (1 - a1) + (1 - a1) * (1 - a2) * options.background[ch];
    EXPECT_NEAR(f.color[p * 3 + ch], expect, 1e-5) << ch;
  }
  EXPECT_NEAR(f.transmittance[p], (1 - a1) * (1 - a2), 1e-6);
  // An empty cloud is the background, T = 1.
  scene::GaussianCloud empty;
  ASSERT_TRUE(renderer->Render(empty, cam, options, {.frame = &f}).has_value());
  EXPECT_FLOAT_EQ(f.color[p * 3 + 2], 1.0f);
  EXPECT_FLOAT_EQ(f.transmittance[p], 1.0f);
}

// Opacity 1 saturates at 0.99, and T' < 1e-4 stops a pixel *before* blending that Gaussian.
TEST(RenderAnalytic, AlphaCapAndEarlyStop) {
  scene::Camera cam = FrontCamera(16, 16, 30.0f);
  cam.cx += 0.5f;
  cam.cy += 0.5f;
  scene::GaussianCloud c;
  c.Resize(3, 0);
  const float opacity[3] = {1.0f, 0.9f, 0.95f};
  for (int i = 0; i < 3; ++i) {
    c.pos_z[i] = 1.0f + 0.1f * i;
    c.scale_x[i] = c.scale_y[i] = c.scale_z[i] = 1.0f;
    c.opacity[i] = opacity[i];
    for (int ch = 0; ch < 3; ++ch) {  // red, red, then green
      const float want = (ch == (i < 2 ? 0 : 1)) ? 1.0f : 0.0f;
      c.Sh(size_t(i), 0, ch) = (want - 0.5f) / 0.28209479177387814f;
    }
  }
  RenderOptions options;
  options.background = Eigen::Vector3f(0, 0, 1);
  auto renderer = CreateCpuRenderer();
  FrameBuffer f;
  ASSERT_TRUE(renderer->Render(c, cam, options, {.frame = &f}).has_value());
  const size_t p = size_t(8) * 16 + 8;
  // 1: alpha 0.99, T -> 0.01. 2: T -> 0.001 >= 1e-4, blended. 3: 0.001 * 0.05 < 1e-4, stop.
  const float t1 = 1 - 0.99f, t2 = t1 * (1 - 0.9f);
  EXPECT_NEAR(f.transmittance[p], t2, 1e-7);
  EXPECT_NEAR(f.color[p * 3 + 0], 0.99f + 0.9f * t1, 1e-5);
  EXPECT_NEAR(f.color[p * 3 + 1], 0.0f, 1e-7);  // the stopping Gaussian adds nothing
  EXPECT_NEAR(f.color[p * 3 + 2], t2, 1e-6);
}

// Degree 1: colour = C0 dc + 0.5 - C1 y k1 + C1 z k2 - C1 x k3 with d from camera to mean.
TEST(RenderAnalytic, ShDegreeOneFollowsViewDirection) {
  scene::GaussianCloud c;
  c.Resize(1, 1);
  c.scale_x[0] = c.scale_y[0] = c.scale_z[0] = 0.05f;
  c.opacity[0] = 0.9f;
  const float k[3] = {0.3f, -0.2f, 0.4f};  // red channel coefficients 1..3
  c.Sh(0, 1, 0) = k[0];
  c.Sh(0, 2, 0) = k[1];
  c.Sh(0, 3, 0) = k[2];
  RenderOptions options;
  options.background = Eigen::Vector3f::Zero();
  auto renderer = CreateCpuRenderer();
  FrameBuffer f;
  std::vector<float> seen;
  for (float yaw : {0.0f, 60.0f, -60.0f, 180.0f}) {
    scene::OrbitCamera orbit;
    orbit.yaw_degrees = yaw;
    orbit.width = orbit.height = 32;
    scene::Camera cam = orbit.ToCamera();
    cam.cx += 0.5f;
    cam.cy += 0.5f;
    ASSERT_TRUE(renderer->Render(c, cam, options, {.frame = &f}).has_value());
    const Eigen::Vector3f d = (Eigen::Vector3f::Zero() - cam.Position()).normalized();
    const float c1 = 0.4886025119029199f;
    const float colour = std::max(0.0f, 0.5f - c1 * d.y() * k[0] + c1 * d.z() * k[1] - c1 * d.x() * k[2]);
    const size_t p = size_t(16) * 32 + 16;
    EXPECT_NEAR(f.color[p * 3], colour * 0.9f, 1e-5) << "yaw " << yaw;
    EXPECT_NEAR(f.color[p * 3 + 1], 0.5f * 0.9f, 1e-5);  // green has DC 0 only
    seen.push_back(f.color[p * 3]);
  }
  EXPECT_GT(std::abs(seen[1] - seen[2]), 0.1f);
  EXPECT_GT(std::abs(seen[0] - seen[3]), 0.1f);
}

TEST(RenderOutput, EightBitRoundingAndAlpha) {
  scene::Camera cam = FrontCamera(20, 20);
  auto cloud = RandomScene(11, 300, 0);
  auto renderer = CreateCpuRenderer();
  FrameBuffer f;
  core::Image rgb(0, 0, 3), rgba(0, 0, 4);
  RenderOptions options;
  ASSERT_TRUE(renderer->Render(cloud, cam, options, {.frame = &f, .image = &rgb}).has_value());
  ASSERT_TRUE(renderer->Render(cloud, cam, options, {.image = &rgba}).has_value());
  ASSERT_EQ(rgb.width, 20);
  ASSERT_EQ(rgba.channels, 4);
  for (size_t p = 0; p < 400; ++p) {
    for (int ch = 0; ch < 3; ++ch) {
      const float v = std::clamp(f.color[p * 3 + ch], 0.0f, 1.0f);
      EXPECT_EQ(rgb.pixels[p * 3 + ch], uint8_t(std::floor(v * 255.0f + 0.5f)));
      EXPECT_EQ(rgba.pixels[p * 4 + ch], rgb.pixels[p * 3 + ch]);
    }
    const float a = std::clamp(1.0f - f.transmittance[p], 0.0f, 1.0f);
    EXPECT_EQ(rgba.pixels[p * 4 + 3], uint8_t(std::floor(a * 255.0f + 0.5f)));
  }
  core::Image converted;
  ToImage(f, 3, &converted);
  EXPECT_EQ(converted.pixels, rgb.pixels);
}

// The 8-bit-only output (vectorised on AVX-512) equals converting the float frame, for RGB and
// RGBA and for partial tiles at the right and bottom borders.
TEST(RenderOutput, ImageOnlyEqualsConvertedFrame) {
  const auto cloud = RandomScene(12, 1500, 1);
  for (CpuSimd simd : {CpuSimd::kAvx512, CpuSimd::kAvx2, CpuSimd::kScalar}) {
    if (!Supported(simd)) continue;
    auto renderer = CreateCpuRenderer({.threads = 2, .simd = simd});
    for (auto [w, h] : {std::pair{37, 29}, std::pair{64, 48}, std::pair{15, 70}}) {
      const scene::Camera cam = FrontCamera(w, h);
      FrameBuffer f;
      ASSERT_TRUE(renderer->Render(cloud, cam, {}, {.frame = &f}).has_value());
      for (int channels : {3, 4}) {
        core::Image direct(0, 0, channels), converted;
        ASSERT_TRUE(renderer->Render(cloud, cam, {}, {.image = &direct}).has_value());
        ToImage(f, channels, &converted);
        EXPECT_EQ(direct.pixels, converted.pixels) << PathName(simd) << " " << w << "x" << h
                                                   << " channels " << channels;
      }
    }
  }
}

TEST(RenderBadInput, RejectsHugeAndEmptyImages) {
  auto renderer = CreateCpuRenderer();
  scene::GaussianCloud c;
  FrameBuffer f;
  for (auto [w, h] : {std::pair{0, 10}, std::pair{10, -1}, std::pair{kMaxImageDimension + 1, 8},
                      std::pair{8192, 8192}}) {
    scene::Camera cam = FrontCamera(16, 16);
    cam.width = w;
    cam.height = h;
    auto st = renderer->Render(c, cam, {}, {.frame = &f});
    ASSERT_FALSE(st.has_value()) << w << "x" << h;
    EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(st.error().message.find("image"), std::string::npos) << st.error().message;
  }
  EXPECT_FALSE(renderer->Render(c, FrontCamera(16, 16), {}, {}).has_value());  // no target
  core::Image gray(0, 0, 1);
  EXPECT_FALSE(renderer->Render(c, FrontCamera(16, 16), {}, {.image = &gray}).has_value());
  scene::Camera nan_cam = FrontCamera(16, 16);
  nan_cam.fx = std::nanf("");
  EXPECT_FALSE(renderer->Render(c, nan_cam, {}, {.frame = &f}).has_value());
  scene::GaussianCloud broken = RandomScene(3, 10, 1);
  broken.opacity.pop_back();
  EXPECT_FALSE(renderer->Render(broken, FrontCamera(16, 16), {}, {.frame = &f}).has_value());
}

TEST(RenderBadInput, NonFiniteGaussiansAreSkipped) {
  const auto clean = RandomScene(21, 800, 2);
  auto dirty = clean;
  const float nan = std::nanf(""), inf = INFINITY;
  // Poison a copy of a few Gaussians in every attribute, appended after the clean ones.
  const size_t n = clean.size();
  dirty.Resize(n + 6, clean.sh_degree);
  for (size_t j = 0; j < 6; ++j) {
    const size_t i = n + j;
    dirty.pos_z[i] = 1.5f;
    dirty.scale_x[i] = dirty.scale_y[i] = dirty.scale_z[i] = 0.05f;
    dirty.opacity[i] = 0.9f;
  }
  dirty.pos_x[n] = nan;
  dirty.scale_y[n + 1] = inf;
  dirty.rot_w[n + 2] = nan;
  dirty.opacity[n + 3] = nan;
  dirty.Sh(n + 4, 1, 2) = inf;
  dirty.pos_z[n + 5] = -inf;  // behind the camera: culled, not counted as bad
  auto renderer = CreateCpuRenderer();
  FrameBuffer a, b;
  scene::Camera cam = FrontCamera(64, 48);
  ASSERT_TRUE(renderer->Render(clean, cam, {}, {.frame = &a}).has_value());
  ASSERT_TRUE(renderer->Render(dirty, cam, {}, {.frame = &b}).has_value());
  EXPECT_EQ(renderer->LastStats().dropped_non_finite, 5);
  EXPECT_EQ(a.color, b.color);
  for (float v : b.color) ASSERT_TRUE(std::isfinite(v));
}

TEST(RenderDeterminism, ThreadsAndRepeatsGiveIdenticalImages) {
  const auto cloud = RandomScene(8, 3000, 3);
  scene::Camera cam = FrontCamera(96, 80);
  FrameBuffer one, two, again;
  auto r1 = CreateCpuRenderer({.threads = 1});
  auto r2 = CreateCpuRenderer({.threads = 3});
  ASSERT_TRUE(r1->Render(cloud, cam, {}, {.frame = &one}).has_value());
  ASSERT_TRUE(r2->Render(cloud, cam, {}, {.frame = &two}).has_value());
  ASSERT_TRUE(r2->Render(cloud, cam, {}, {.frame = &again}).has_value());
  EXPECT_EQ(one.color, two.color);
  EXPECT_EQ(two.color, again.color);
}

}  // namespace
}  // namespace splatcast::render
