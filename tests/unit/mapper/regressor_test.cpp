#include <splatcast/mapper/regressor.h>

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include <Eigen/QR>

#include <splatcast/test/support.h>

namespace splatcast::mapper {
namespace {

struct Problem {
  Eigen::MatrixXd x, y, w_true, w_er;
};

// Known W plus noise; x in [0, 1] like ARKit weights.
Problem MakeProblem(int t, int d, unsigned seed, double noise = 0.01) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  Problem p;
  p.x.resize(t, 51);
  for (Eigen::Index i = 0; i < p.x.size(); ++i) p.x.data()[i] = u(rng) * u(rng);
  p.w_true.resize(51, d);
  for (Eigen::Index i = 0; i < p.w_true.size(); ++i) p.w_true.data()[i] = n(rng);
  p.w_er = p.w_true;
  for (Eigen::Index i = 0; i < p.w_er.size(); ++i) p.w_er.data()[i] += 0.5 * n(rng);
  p.y = p.x * p.w_true;
  for (Eigen::Index i = 0; i < p.y.size(); ++i) p.y.data()[i] += noise * n(rng);
  return p;
}

double RelErr(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / b.norm();
}

// Ridge as an augmented least-squares problem [X; sqrt(T a) I] W = [Y; 0], solved by Householder
// QR: an algorithm independent of the normal equations the library solves.
Eigen::MatrixXd RidgeByQr(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, double alpha) {
  const Eigen::Index t = x.rows();
  Eigen::MatrixXd a(t + 51, 51);
  a << x, std::sqrt(double(t) * alpha) * Eigen::MatrixXd::Identity(51, 51);
  Eigen::MatrixXd b(t + 51, y.cols());
  b << y, Eigen::MatrixXd::Zero(51, y.cols());
  return a.householderQr().solve(b);
}

TEST(RidgeTest, EqualsIndependentClosedForm) {
  for (double alpha : {1e-3, 0.1, 1.0, 10.0}) {
    SCOPED_TRACE(alpha);
    Problem p = MakeProblem(500, 103, 1);
    TrainOptions o;
    o.method = Method::kRidge;
    o.alpha = alpha;
    auto r = Regressor::Fit(p.x, p.y, o);
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    const double err = RelErr(r->weights(), RidgeByQr(p.x, p.y, alpha));
    EXPECT_LT(err, 1e-8) << "relative error " << err;
    EXPECT_EQ(r->bias().norm(), 0.0);
  }
}

TEST(RidgeTest, InterceptMatchesCentredClosedForm) {
  Problem p = MakeProblem(300, 20, 2);
  p.y.rowwise() += Eigen::RowVectorXd::LinSpaced(20, -1, 1);
  TrainOptions o;
  o.method = Method::kRidge;
  o.intercept = true;
  auto r = Regressor::Fit(p.x, p.y, o);
  ASSERT_TRUE(r.has_value());
  Eigen::RowVectorXd xm = p.x.colwise().mean(), ym = p.y.colwise().mean();
  Eigen::MatrixXd w = RidgeByQr(p.x.rowwise() - xm, p.y.rowwise() - ym, o.alpha);
  EXPECT_LT(RelErr(r->weights(), w), 1e-8);
  EXPECT_LT(RelErr(r->bias().transpose(), ym - xm * w), 1e-8);
}

TEST(RidgeErTest, SatisfiesNormalEquationsEqualsRrAtZeroAndTendsToPrior) {
  Problem p = MakeProblem(400, 103, 3);
  const double t = double(p.x.rows());
  for (double lambda : {0.0, 0.3, 1.0, 5.0}) {
    SCOPED_TRACE(lambda);
    TrainOptions o;
    o.method = Method::kRidgeEr;
    o.lambda = lambda;
    auto r = Regressor::Fit(p.x, p.y, o, p.w_er);
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    const Eigen::MatrixXd& w = r->weights();
    Eigen::MatrixXd lhs = (p.x.transpose() * p.x / t +
                           (o.alpha + lambda) * Eigen::MatrixXd::Identity(51, 51)) * w;
    Eigen::MatrixXd rhs = p.x.transpose() * p.y / t + lambda * p.w_er;
    EXPECT_LT(RelErr(lhs, rhs), 1e-10);
  }
  TrainOptions rr;
  rr.method = Method::kRidge;
  TrainOptions er0;
  er0.method = Method::kRidgeEr;
  er0.lambda = 0;
  auto a = Regressor::Fit(p.x, p.y, rr);
  auto b = Regressor::Fit(p.x, p.y, er0, p.w_er);
  ASSERT_TRUE(a.has_value() && b.has_value());
  EXPECT_LT(RelErr(b->weights(), a->weights()), 1e-12);
  // Distance to W_ER decreases monotonically and vanishes as lambda grows.
  double last = 1e300;
  for (double lambda : {0.1, 1.0, 10.0, 100.0, 1e4, 1e7}) {
    TrainOptions o;
    o.method = Method::kRidgeEr;
    o.lambda = lambda;
    auto r = Regressor::Fit(p.x, p.y, o, p.w_er);
    ASSERT_TRUE(r.has_value());
    const double dist = RelErr(r->weights(), p.w_er);
    EXPECT_LT(dist, last);
    last = dist;
  }
  EXPECT_LT(last, 1e-6);
}

TEST(RegressorTest, BadInputsAreErrors) {
  Problem p = MakeProblem(50, 10, 4);
  TrainOptions o;
  o.method = Method::kRidge;
  EXPECT_FALSE(Regressor::Fit(Eigen::MatrixXd(0, 51), Eigen::MatrixXd(0, 10), o).has_value());
  auto mismatch = Regressor::Fit(p.x, p.y.topRows(49), o);
  ASSERT_FALSE(mismatch.has_value());
  EXPECT_NE(mismatch.error().message.find("T = 50"), std::string::npos);
  EXPECT_FALSE(Regressor::Fit(p.x.leftCols(50), p.y, o).has_value());
  Eigen::MatrixXd xn = p.x;
  xn(3, 3) = std::nan("");
  EXPECT_FALSE(Regressor::Fit(xn, p.y, o).has_value());
  o.method = Method::kRidgeEr;
  auto no_prior = Regressor::Fit(p.x, p.y, o);
  ASSERT_FALSE(no_prior.has_value());
  EXPECT_NE(no_prior.error().message.find("W_ER"), std::string::npos);
  o.alpha = -1;
  EXPECT_FALSE(Regressor::Fit(p.x, p.y, o, p.w_er).has_value());
}

TEST(KnnTest, AveragesTheThreeNearest) {
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(5, 51), y(5, 4);
  for (int i = 0; i < 5; ++i) {
    x(i, 0) = i;  // points on a line
    y.row(i) = Eigen::RowVector4d(i, 10 * i, 0, 1);
  }
  TrainOptions o;
  o.method = Method::kKnn;
  auto r = Regressor::Fit(x, y, o);
  ASSERT_TRUE(r.has_value());
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(1, 51);
  q(0, 0) = 3.9;  // nearest: 4, 3, 2
  Eigen::MatrixXd out = r->Predict(q);
  EXPECT_NEAR(out(0, 0), 3.0, 1e-6);
  EXPECT_NEAR(out(0, 1), 30.0, 1e-5);
}

TEST(MlpTest, LearnsANonlinearMapAndIsSeeded) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  const int t = 2000;
  Eigen::MatrixXd x(t, 51), y(t, 6);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = u(rng);
  for (int i = 0; i < t; ++i) {
    y(i, 0) = std::max(0.0, x(i, 0) - 0.5);
    y(i, 1) = x(i, 1) * x(i, 2);
    y(i, 2) = x(i, 3);
    y(i, 3) = 0.1 * x(i, 4);
    y(i, 4) = -x(i, 5);
    y(i, 5) = x(i, 6) * x(i, 6);
  }
  TrainOptions o;
  o.method = Method::kMlp;  // the default network: the paper's 51 -> 32 -> 64 -> D
  o.seed = 7;
  auto a = Regressor::Fit(x, y, o);
  auto b = Regressor::Fit(x, y, o);
  ASSERT_TRUE(a.has_value() && b.has_value());
  EXPECT_EQ(a->Predict(x.topRows(10)), b->Predict(x.topRows(10)));  // same seed, same model
  Eigen::MatrixXd pred = a->Predict(x);
  const double rmse = std::sqrt((pred - y).array().square().mean());
  const double baseline = std::sqrt((y.rowwise() - y.colwise().mean()).array().square().mean());
  EXPECT_LT(rmse, 0.25 * baseline) << "rmse " << rmse << " vs predicting the mean " << baseline;
  EXPECT_GT(a->mlp_epochs(), 1);
}

TEST(MlpTest, IsThePapersOneNetworkWithHidden32Then64) {
  TrainOptions o;
  o.method = Method::kMlp;
  EXPECT_EQ(o.mlp_hidden, (std::vector<int>{32, 64}));
  EXPECT_EQ(o.Label(), "MLP (32-64)");
  o.mlp_max_epochs = 2;
  Problem p = MakeProblem(120, 9, 3);
  auto r = Regressor::Fit(p.x, p.y, o);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_EQ(r->mlp_layer_widths(), (std::vector<int>{51, 32, 64, 9}));
  // The file keeps the three layers, and a file from the earlier one-hidden-layer MLP loads.
  auto dir = test::ScratchDir();
  ASSERT_TRUE(r->Save(dir / "mlp.npz").has_value());
  auto back = Regressor::Load(dir / "mlp.npz");
  ASSERT_TRUE(back.has_value()) << back.error().ToString();
  EXPECT_EQ(back->mlp_layer_widths(), (std::vector<int>{51, 32, 64, 9}));
  EXPECT_EQ(back->options().mlp_hidden, (std::vector<int>{32, 64}));
  o.mlp_hidden = {16};
  auto one = Regressor::Fit(p.x, p.y, o);
  ASSERT_TRUE(one.has_value());
  EXPECT_EQ(one->mlp_layer_widths(), (std::vector<int>{51, 16, 9}));
  ASSERT_TRUE(one->Save(dir / "one.npz").has_value());
  auto one_back = Regressor::Load(dir / "one.npz");
  ASSERT_TRUE(one_back.has_value()) << one_back.error().ToString();
  EXPECT_LT((one_back->Predict(p.x) - one->Predict(p.x)).cwiseAbs().maxCoeff(), 1e-6);
  o.mlp_hidden = {};
  EXPECT_FALSE(o.Validate().has_value());
  o.mlp_hidden = {32, 0};
  EXPECT_FALSE(o.Validate().has_value());
}

TEST(MlpTest, TwoHiddenLayersLearnAKnownNonlinearMapBeyondLinear) {
  // y = |x0 - x1| and x2 * x3 (no linear map fits them): the 32 -> 64 network gets close, the
  // best linear fit does not.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  const int t = 3000;
  Eigen::MatrixXd x(t, 51), y(t, 4);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = u(rng);
  for (int i = 0; i < t; ++i) {
    y(i, 0) = std::abs(x(i, 0) - x(i, 1));
    y(i, 1) = x(i, 2) * x(i, 3);
    y(i, 2) = 0;
    y(i, 3) = 0;
  }
  TrainOptions o;
  o.method = Method::kMlp;
  o.seed = 1;
  auto mlp = Regressor::Fit(x, y, o);
  TrainOptions lin;
  lin.method = Method::kRidge;
  lin.alpha = 1e-6;
  lin.intercept = true;
  auto rr = Regressor::Fit(x, y, lin);
  ASSERT_TRUE(mlp.has_value() && rr.has_value());
  auto rmse = [&](const Regressor& r) {
    return std::sqrt((r.Predict(x).leftCols(2) - y.leftCols(2)).array().square().mean());
  };
  EXPECT_LT(rmse(*mlp), 0.5 * rmse(*rr)) << "mlp " << rmse(*mlp) << " linear " << rmse(*rr);
  EXPECT_LT(rmse(*mlp), 0.05);
}

TEST(RegressorTest, SaveLoadRoundTripEveryMethod) {
  Problem p = MakeProblem(200, 13, 6);
  auto dir = test::ScratchDir();
  for (Method m : {Method::kRidge, Method::kRidgeEr, Method::kKnn, Method::kMlp}) {
    SCOPED_TRACE(ToString(m));
    TrainOptions o;
    o.method = m;
    o.mlp_max_epochs = 5;
    o.intercept = m == Method::kRidge;
    auto r = Regressor::Fit(p.x, p.y, o, p.w_er);
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    auto path = dir / (std::string(ToString(m)) + ".npz");
    ASSERT_TRUE(r->Save(path).has_value());
    auto back = Regressor::Load(path);
    ASSERT_TRUE(back.has_value()) << back.error().ToString();
    EXPECT_EQ(back->method(), m);
    EXPECT_EQ(back->num_outputs(), 13);
    EXPECT_EQ(back->options().intercept, o.intercept);
    Eigen::MatrixXd q = p.x.topRows(7);
    EXPECT_LT((back->Predict(q) - r->Predict(q)).cwiseAbs().maxCoeff(), 1e-6);
    // PredictOne agrees with the batch path.
    Eigen::Matrix<float, 51, 1> xf = q.row(2).transpose().cast<float>();
    std::vector<float> y1(13);
    back->PredictOne(xf.data(), y1.data());
    Eigen::MatrixXd batch = back->Predict(q.row(2));
    for (int j = 0; j < 13; ++j) EXPECT_NEAR(y1[j], batch(0, j), 1e-4);
  }
  EXPECT_FALSE(Regressor::Load(dir / "absent.npz").has_value());
}

}  // namespace
}  // namespace splatcast::mapper
