#include <splatcast/mapper/metrics.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "tiny_model.h"

namespace splatcast::mapper {
namespace {

class MetricsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = testing::TinyModel();
    fitter_ = std::make_unique<ExpressionJawFitter>(
        std::move(ExpressionJawFitter::Create(model_, {}, {})).value());
    std::mt19937 rng(1);
    std::normal_distribution<double> n(0, 1);
    y_.resize(40, 15);
    // Smooth trajectories, like real motion.
    for (Eigen::Index t = 0; t < y_.rows(); ++t) {
      for (Eigen::Index k = 0; k < y_.cols(); ++k) y_(t, k) = std::sin(0.15 * double(t) + double(k) + n(rng) * 0.01);
    }
    y_.rightCols(3) *= 0.05;
  }
  flame::FlameModel model_;
  std::unique_ptr<ExpressionJawFitter> fitter_;
  Eigen::MatrixXd y_;
};

TEST_F(MetricsTest, PerfectPredictionAndKnownOffset) {
  std::vector<bool> upper(240, false);
  for (int v = 0; v < 240; v += 3) upper[size_t(v)] = true;
  MeshEvaluator ev(*fitter_, upper, {});
  auto same = ev.Evaluate(y_, y_, 30.0);
  ASSERT_TRUE(same.has_value());
  EXPECT_EQ(same->mve, 0.0);
  EXPECT_EQ(same->fdd, 0.0);
  EXPECT_EQ(same->fdd_abs, 0.0);
  EXPECT_EQ(same->msi, same->msi_gt);
  EXPECT_GT(same->msi, 0.0);
  EXPECT_NEAR(same->accel_ratio, 1.0, 1e-12);
  // Offset expression 0 by 1 with zero jaw: the error at each vertex is that component's
  // displacement, computed here straight from the basis.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(3, 15), b = a;
  b(1, 0) = 1.0;
  auto off = ev.Evaluate(b, a, 30.0);
  ASSERT_TRUE(off.has_value());
  double mx = 0;
  for (int v = 0; v < 240; ++v) mx = std::max(mx, double(model_.exprdirs.block<3, 1>(3 * v, 0).norm()));
  EXPECT_NEAR(off->per_frame_max[1], mx, 1e-7);
  EXPECT_NEAR(off->mve, mx / 3, 1e-7);
  EXPECT_NEAR(off->expr_rmse, std::sqrt(1.0 / 36), 1e-12);
  // Jitter on the prediction lowers MSI below the ground truth's and raises the ratio above 1.
  Eigen::MatrixXd noisy = y_;
  for (Eigen::Index t = 0; t < noisy.rows(); t += 2) noisy.row(t).head(12).array() += 0.5;
  auto j = ev.Evaluate(noisy, y_, 30.0);
  ASSERT_TRUE(j.has_value());
  EXPECT_LT(j->msi, 0.5 * j->msi_gt);
  EXPECT_GT(j->accel_ratio, 1.2);
  EXPECT_GT(j->fdd_abs, 0.0);
  EXPECT_FALSE(ev.Evaluate(y_.topRows(3), y_, 30.0).has_value());
  EXPECT_FALSE(ev.Evaluate(Eigen::MatrixXd(0, 15), Eigen::MatrixXd(0, 15), 30.0).has_value());
  EXPECT_FALSE(ev.Evaluate(y_, y_, 0.0).has_value());
}

// With zero jaw the tiny model's mesh is v0 + E psi, so a sequence on expression component 0
// alone moves vertex v by psi_t * E_v: every metric below has a closed form in |E_v|.
class AnalyticMetricsTest : public MetricsTest {
 protected:
  Eigen::MatrixXd OnComponent0(const std::vector<double>& psi) const {
    Eigen::MatrixXd y = Eigen::MatrixXd::Zero(Eigen::Index(psi.size()), 15);
    for (size_t t = 0; t < psi.size(); ++t) y(Eigen::Index(t), 0) = psi[t];
    return y;
  }
  double MeanSquaredNorm0() const {  // mean over vertices of |E_v|^2 (metres^2)
    double s = 0;
    for (int v = 0; v < 240; ++v) s += model_.exprdirs.block<3, 1>(3 * v, 0).cast<double>().squaredNorm();
    return s / 240;
  }
};

TEST_F(AnalyticMetricsTest, MsiOfConstantAccelerationIsInfiniteNotAnError) {
  MeshEvaluator ev(*fitter_, {}, {});
  std::vector<double> psi;
  for (int t = 0; t < 30; ++t) psi.push_back(0.01 * t * t);  // a = 0.02 E_v per frame^2, constant
  auto m = ev.Evaluate(OnComponent0(psi), OnComponent0(psi), 30.0);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->accel_var, 0.0);
  EXPECT_TRUE(std::isinf(m->msi));
  EXPECT_TRUE(std::isinf(m->msi_gt));
  EXPECT_NEAR(m->accel_ratio, 1.0, 1e-9);
  // A still face and a sequence too short to have an acceleration: zero variance too.
  auto still = ev.Evaluate(OnComponent0(std::vector<double>(10, 0.3)),
                           OnComponent0(std::vector<double>(10, 0.3)), 30.0);
  ASSERT_TRUE(still.has_value());
  EXPECT_TRUE(std::isinf(still->msi));
  EXPECT_EQ(still->accel_ratio, 0.0);
  auto two = ev.Evaluate(OnComponent0({0.0, 1.0}), OnComponent0({0.0, 1.0}), 30.0);
  ASSERT_TRUE(two.has_value());
  EXPECT_TRUE(std::isinf(two->msi));
  EXPECT_EQ(MsiFromVariance(0.0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(MsiFromVariance(4.0), 0.25);
}

TEST_F(AnalyticMetricsTest, MsiOfAnAlternatingSequenceMatchesTheHandComputedValue) {
  // psi_t = A (-1)^t: the second difference is -4 A (-1)^t, mean 0 over an even count, so the
  // variance at vertex v is 16 A^2 |E_v|^2 (mm/s^2 squared: x (1e3 fps^2)^2).
  MeshEvaluator ev(*fitter_, {}, {});
  const double amp = 0.5, fps = 30.0;
  std::vector<double> psi;
  for (int t = 0; t < 22; ++t) psi.push_back(t % 2 ? -amp : amp);  // 20 accelerations
  auto m = ev.Evaluate(OnComponent0(psi), OnComponent0(std::vector<double>(22, 0.0)), fps);
  ASSERT_TRUE(m.has_value());
  const double scale = 1e3 * fps * fps;
  const double var = 16 * amp * amp * MeanSquaredNorm0() * scale * scale;
  EXPECT_NEAR(m->accel_var / var, 1.0, 1e-6);
  EXPECT_NEAR(m->msi * var, 1.0, 1e-6);
  EXPECT_TRUE(std::isinf(m->msi_gt));  // the ground truth is still
  // At 60 fps the same frames are 4 times the acceleration (fps^2), 16 times the variance.
  auto m60 = ev.Evaluate(OnComponent0(psi), OnComponent0(std::vector<double>(22, 0.0)), 60.0);
  ASSERT_TRUE(m60.has_value());
  EXPECT_NEAR(m->msi / m60->msi, 16.0, 1e-6);
}

TEST_F(AnalyticMetricsTest, MsiOfWhiteNoiseIsOneOverSixSigmaSquared) {
  // i.i.d. psi_t ~ N(0, s^2): a_t = x_{t+1} - 2 x_t + x_{t-1} has variance (1 + 4 + 1) s^2.
  // Exact check against the sample variance of that series, and the expectation to 3 %.
  MeshEvaluator ev(*fitter_, {}, {});
  std::mt19937 rng(4);
  const double sigma = 0.2, fps = 30.0;
  std::normal_distribution<double> n(0, sigma);
  std::vector<double> psi(20000);
  for (double& p : psi) p = n(rng);
  auto m = ev.Evaluate(OnComponent0(psi), OnComponent0(psi), fps);
  ASSERT_TRUE(m.has_value());
  double sum = 0, sum2 = 0;
  const size_t count = psi.size() - 2;
  for (size_t t = 1; t + 1 < psi.size(); ++t) {
    const double a = psi[t + 1] - 2 * psi[t] + psi[t - 1];
    sum += a;
    sum2 += a * a;
  }
  const double sample_var = sum2 / double(count) - (sum / double(count)) * (sum / double(count));
  const double scale = 1e3 * fps * fps;
  const double k = MeanSquaredNorm0() * scale * scale;
  EXPECT_NEAR(m->msi * sample_var * k, 1.0, 1e-6);
  EXPECT_NEAR(m->msi * 6 * sigma * sigma * k, 1.0, 0.03);
}

TEST_F(AnalyticMetricsTest, FddIsSignedGroundTruthMinusPredictionAndFddAbsIsNot) {
  // Every vertex is upper face. dyn_v = std_t |psi_t| |E_v|; a prediction at half the motion has
  // FDD = +dyn/2 (too little motion), one at twice the motion FDD = -dyn; FDD-abs is |.| of each.
  std::vector<bool> upper(240, true);
  MeshEvaluator ev(*fitter_, upper, {});
  std::vector<double> gt, half, twice;
  for (int t = 0; t < 50; ++t) {
    const double p = 0.1 + std::sin(0.3 * t);
    gt.push_back(p);
    half.push_back(0.5 * p);
    twice.push_back(2 * p);
  }
  double s = 0, s2 = 0;
  for (double p : gt) {
    s += std::abs(p);
    s2 += p * p;
  }
  const double sd = std::sqrt(s2 / 50 - (s / 50) * (s / 50));
  double mean_norm = 0;
  for (int v = 0; v < 240; ++v) mean_norm += model_.exprdirs.block<3, 1>(3 * v, 0).cast<double>().norm();
  const double dyn = sd * mean_norm / 240;
  auto h = ev.Evaluate(OnComponent0(half), OnComponent0(gt), 30.0);
  auto w = ev.Evaluate(OnComponent0(twice), OnComponent0(gt), 30.0);
  ASSERT_TRUE(h.has_value() && w.has_value());
  EXPECT_NEAR(h->fdd / dyn, 0.5, 1e-6);
  EXPECT_NEAR(h->fdd_abs / dyn, 0.5, 1e-6);
  EXPECT_NEAR(w->fdd / dyn, -1.0, 1e-6);
  EXPECT_NEAR(w->fdd_abs / dyn, 1.0, 1e-6);
}

TEST_F(MetricsTest, DisentanglementIsTheShareOutsideTheRegion) {
  // Regions: blendshape b owns the vertices that expression component (b % 12) moves most.
  Eigen::MatrixXf regions = Eigen::MatrixXf::Zero(240, 51);
  for (int v = 0; v < 240; ++v) regions(v, 0) = v < 120 ? 1.f : 0.f;
  MeshEvaluator ev(*fitter_, {}, regions);
  Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(51, 15);
  rows(0, 0) = 1.0;  // only blendshape 0 moves; the others move nothing and are skipped
  auto d = ev.DisentanglementOfRows(rows);
  ASSERT_TRUE(d.has_value());
  double inside = 0, all = 0;
  for (int v = 0; v < 240; ++v) {
    const double n = model_.exprdirs.block<3, 1>(3 * v, 0).norm();
    all += n;
    if (v < 120) inside += n;
  }
  EXPECT_NEAR(*d, (all - inside) / all, 1e-6);
  Regressor r = Regressor::FromLinear(rows, Eigen::VectorXd::Constant(15, 0.3));
  auto dm = ev.Disentanglement(r);
  ASSERT_TRUE(dm.has_value());
  EXPECT_NEAR(*dm, *d, 1e-6);  // the bias cancels
  MeshEvaluator no_regions(*fitter_, {}, {});
  EXPECT_FALSE(no_regions.DisentanglementOfRows(rows).has_value());
}

}  // namespace
}  // namespace splatcast::mapper
