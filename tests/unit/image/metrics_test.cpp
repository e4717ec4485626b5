#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <splatcast/image/metrics.h>

namespace splatcast::image {
namespace {

core::Image RandomImage(int w, int h, int c, uint32_t seed) {
  std::mt19937 rng(seed);
  core::Image img(w, h, c);
  for (auto& p : img.pixels) p = uint8_t(rng() % 256);
  return img;
}

TEST(Psnr, IdenticalIsInfiniteAndKnownNoiseFollowsTheFormula) {
  const auto a = RandomImage(20, 10, 3, 1);
  EXPECT_TRUE(std::isinf(*Psnr(a, a)));
  // Alternating +-d on a mid-grey image: MSE = d^2 exactly.
  core::Image g(16, 16, 3), n(16, 16, 3);
  for (size_t i = 0; i < g.pixels.size(); ++i) {
    g.pixels[i] = 128;
    n.pixels[i] = uint8_t(i % 2 ? 128 + 5 : 128 - 5);
  }
  EXPECT_NEAR(*Psnr(g, n), 10 * std::log10(255.0 * 255.0 / 25.0), 1e-9);
  // Alpha is not a colour channel.
  core::Image ra(4, 4, 4), rb(4, 4, 4);
  for (size_t i = 0; i < ra.pixels.size(); ++i) {
    ra.pixels[i] = 10;
    rb.pixels[i] = (i % 4 == 3) ? 200 : 10;
  }
  EXPECT_TRUE(std::isinf(*Psnr(ra, rb)));
}

TEST(Ssim, IdenticalIsOneAndDegradationLowersIt) {
  const auto a = RandomImage(32, 24, 3, 2);
  EXPECT_NEAR(*Ssim(a, a), 1.0, 1e-12);
  auto b = a;
  std::mt19937 rng(3);
  for (auto& p : b.pixels) p = uint8_t(std::clamp(int(p) + int(rng() % 41) - 20, 0, 255));
  const double s = *Ssim(a, b);
  EXPECT_LT(s, 0.99);
  EXPECT_GT(s, 0.3);
}

// Independent direct computation: every valid 11x11 window, 2-D Gaussian weights, per the
// SSIM formula of Wang et al. (2004), on one 14x13 grey image.
TEST(Ssim, MatchesDirectWindowComputation) {
  const int w = 14, h = 13;
  const auto a = RandomImage(w, h, 1, 4), b = RandomImage(w, h, 1, 5);
  double g[11], sum = 0;
  for (int i = 0; i < 11; ++i) sum += g[i] = std::exp(-(i - 5) * (i - 5) / (2 * 1.5 * 1.5));
  const double c1 = (0.01 * 255) * (0.01 * 255), c2 = (0.03 * 255) * (0.03 * 255);
  double total = 0;
  int count = 0;
  for (int oy = 0; oy + 11 <= h; ++oy)
    for (int ox = 0; ox + 11 <= w; ++ox) {
      double mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
      for (int j = 0; j < 11; ++j)
        for (int i = 0; i < 11; ++i) {
          const double wt = g[i] * g[j] / (sum * sum);
          const double x = a.pixels[size_t(oy + j) * w + ox + i];
          const double y = b.pixels[size_t(oy + j) * w + ox + i];
          mx += wt * x;
          my += wt * y;
          sxx += wt * x * x;
          syy += wt * y * y;
          sxy += wt * x * y;
        }
      const double vx = sxx - mx * mx, vy = syy - my * my, cov = sxy - mx * my;
      total += (2 * mx * my + c1) * (2 * cov + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2));
      ++count;
    }
  EXPECT_NEAR(*Ssim(a, b), total / count, 1e-12);
  EXPECT_EQ(count, 4 * 3);
}

TEST(Metrics, BadInputIsAnError) {
  const auto a = RandomImage(20, 20, 3, 6);
  EXPECT_FALSE(Psnr(a, RandomImage(20, 21, 3, 6)).has_value());
  EXPECT_FALSE(Ssim(a, RandomImage(20, 20, 4, 6)).has_value());
  EXPECT_FALSE(Ssim(RandomImage(10, 30, 3, 1), RandomImage(10, 30, 3, 2)).has_value());
  EXPECT_FALSE(Psnr(core::Image(), core::Image()).has_value());
}

TEST(TemporalStability, AdjacentFrameMeans) {
  TemporalStability t;
  const auto a = RandomImage(16, 16, 3, 7), b = RandomImage(16, 16, 3, 8);
  ASSERT_TRUE(t.Add(a).has_value());
  EXPECT_EQ(t.pairs(), 0);
  ASSERT_TRUE(t.Add(a).has_value());  // identical: SSIM 1; excluded from ITF, counted apart
  ASSERT_TRUE(t.Add(b).has_value());
  EXPECT_EQ(t.pairs(), 2);
  EXPECT_EQ(t.identical_pairs(), 1);
  EXPECT_NEAR(t.Isi(), (1.0 + *Ssim(a, b)) / 2, 1e-12);
  EXPECT_NEAR(t.Itf(), *Psnr(a, b), 1e-12);  // the identical pair does not inflate ITF
  EXPECT_FALSE(t.Add(RandomImage(8, 8, 3, 1)).has_value());
}

TEST(TemporalStability, IdenticalFramesAreExcludedFromItfNotCapped) {
  // A run of repeats (as KNN produces) between two different frames: ITF is the PSNR of the
  // one changing pair, whatever the number of repeats; all-identical is a still image (+inf).
  const auto a = RandomImage(16, 16, 3, 7), b = RandomImage(16, 16, 3, 8);
  TemporalStability repeats;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(repeats.Add(a).has_value());
  ASSERT_TRUE(repeats.Add(b).has_value());
  EXPECT_EQ(repeats.pairs(), 5);
  EXPECT_EQ(repeats.identical_pairs(), 4);
  EXPECT_NEAR(repeats.Itf(), *Psnr(a, b), 1e-12);
  TemporalStability still;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(still.Add(a).has_value());
  EXPECT_EQ(still.identical_pairs(), 2);
  EXPECT_TRUE(std::isinf(still.Itf()));
  EXPECT_EQ(still.Isi(), 1.0);
}

}  // namespace
}  // namespace splatcast::image
