#include <splatcast/dataset/synthetic.h>

#include <gtest/gtest.h>

#include <random>

#include <splatcast/mapper/flame_fit.h>
#include <splatcast/test/support.h>

#include "../mapper/tiny_model.h"

namespace splatcast::dataset {
namespace {

// A tiny model whose 51 ARKit fields lie in its expression span: field b = E c_b, so a tracker
// must recover psi = sum_b a_b c_b exactly for the generic performer.
struct Fixture {
  flame::FlameModel model = mapper::testing::TinyModel(240, 12, 6, 5);
  ArkitTruth truth;
  Eigen::MatrixXd coeffs;  // (51, 12)

  Fixture() {
    std::mt19937 rng(9);
    std::normal_distribution<double> n(0, 1);
    coeffs = Eigen::MatrixXd::Zero(51, 12);
    for (int b = 0; b < 51; ++b) {
      coeffs(b, b % 12) = 1.0 + 0.1 * n(rng);
      coeffs(b, (b * 5 + 3) % 12) = 0.3 * n(rng);
    }
    truth.fields = (model.exprdirs.cast<double>() * coeffs.transpose()).cast<float>();
    truth.jaw.setZero();
    truth.jaw(17, 0) = 0.2f;  // jawOpen
    truth.jaw(15, 1) = 0.05f;  // jawLeft
    truth.regions = Eigen::MatrixXf::Zero(240, 51);
    for (int b = 0; b < 51; ++b) {
      for (int v = 0; v < 240; ++v) {
        truth.regions(v, b) = truth.fields.block<3, 1>(3 * v, b).norm() > 0.002f ? 1.f : 0.f;
      }
    }
  }
};

TEST(SyntheticTest, PerformanceLooksLikeAFace) {
  Performance p = GeneratePerformance(900, 30, 3);
  ASSERT_EQ(p.activation.rows(), 900);
  ASSERT_EQ(p.activation.cols(), 51);
  EXPECT_GE(p.activation.minCoeff(), 0.0);
  EXPECT_LE(p.activation.maxCoeff(), 1.0);
  const int blink = *arkit::IndexOf("eyeBlinkLeft"), jaw = *arkit::IndexOf("jawOpen");
  EXPECT_GT(p.activation.col(blink).maxCoeff(), 0.8);  // 30 s has blinks
  EXPECT_GT(p.activation.col(jaw).maxCoeff(), 0.2);    // and speech
  // Blinks are brief: the eye is mostly open.
  EXPECT_LT((p.activation.col(blink).array() > 0.5).cast<double>().mean(), 0.2);
  // ARKit's view differs from the activation (cross-talk, bias, jitter) but tracks it.
  Eigen::MatrixXd x = ObserveArkit(p.activation, 3);
  EXPECT_GT((x - p.activation).cwiseAbs().mean(), 0.01);
  Eigen::VectorXd a = p.activation.col(jaw).array() - p.activation.col(jaw).mean();
  Eigen::VectorXd b = x.col(jaw).array() - x.col(jaw).mean();
  EXPECT_GT(a.dot(b) / (a.norm() * b.norm()), 0.8);
  // Deterministic per seed.
  EXPECT_EQ(GeneratePerformance(50, 30, 3).activation, GeneratePerformance(50, 30, 3).activation);
}

TEST(SyntheticTest, GenericPerformerIsTrackedExactlyAndPriorMatchesTheFields) {
  Fixture f;
  SyntheticOptions o;
  o.seed = 4;
  o.frames = 60;
  o.style = 0;          // the generic performer's own style
  o.expr_noise = 0;
  o.jaw_noise = 0;
  o.tracker_ridge = 0;
  o.fit_vertices = 240;
  auto d = GenerateSubject(f.model, f.truth, o);
  ASSERT_TRUE(d.has_value()) << d.error().ToString();
  ASSERT_TRUE(d->Validate("synthetic").has_value());
  Performance p = GeneratePerformance(60, 30, 4);
  Eigen::MatrixXd want_expr = p.activation * f.coeffs;
  EXPECT_LT((d->expr - want_expr).cwiseAbs().maxCoeff(), 1e-5);
  Eigen::MatrixXd want_jaw = p.activation * f.truth.jaw.cast<double>();
  EXPECT_LT((d->jaw_pose - want_jaw).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(d->shape.size(), 6);
  // Reference meshes of the generic performer give W_ER = [c_b, jaw_b].
  auto ref = GenericReferenceMeshes(f.model, f.truth);
  ASSERT_TRUE(ref.has_value());
  auto dir = test::ScratchDir() / "ref";
  ASSERT_TRUE(WriteReferenceMeshes(dir, f.model, *ref).has_value());
  auto back = ReadReferenceMeshes(dir);
  ASSERT_TRUE(back.has_value()) << back.error().ToString();
  auto fitter = mapper::ExpressionJawFitter::Create(f.model, {}, {});
  ASSERT_TRUE(fitter.has_value());
  auto prior = mapper::FitPrior(*fitter, back->neutral, back->blendshapes);
  ASSERT_TRUE(prior.has_value());
  Eigen::MatrixXd want(51, 15);
  want << f.coeffs, f.truth.jaw.cast<double>();
  EXPECT_LT((prior->w_er - want).cwiseAbs().maxCoeff(), 1e-4);  // OBJ stores floats
}

TEST(SyntheticTest, SubjectsDifferAndRecordingsDrive) {
  Fixture f;
  SyntheticOptions o;
  o.frames = 40;
  o.fit_vertices = 200;
  o.seed = 1;
  auto a = GenerateSubject(f.model, f.truth, o);
  o.seed = 2;
  auto b = GenerateSubject(f.model, f.truth, o);
  ASSERT_TRUE(a.has_value() && b.has_value());
  EXPECT_NE(a->shape, b->shape);
  // Same generic mapping would give the same psi for the same input: the subject's style shows
  // as a residual from the generic linear map.
  Performance p = GeneratePerformance(40, 30, 1);
  const double generic_err = (a->expr - p.activation * f.coeffs).cwiseAbs().mean();
  EXPECT_GT(generic_err, 0.02);

  auto rec = ReadSequence(test::TestDataDir() / "dataset" / "llf_small.csv");
  ASSERT_TRUE(rec.has_value());
  o.recording = &*rec;
  auto r = GenerateSubject(f.model, f.truth, o);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_EQ(r->NumFrames(), 3);
  EXPECT_EQ(r->arkit, WeightsMatrix(*rec));
  EXPECT_NEAR(r->timestamp(1), 2.0 / 60, 1e-9);

  flame::FlameModel bare = f.model;
  auto missing = ArkitTruthFromModel(bare);
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("arkit_fields"), std::string::npos);
}

}  // namespace
}  // namespace splatcast::dataset

namespace splatcast::dataset {
namespace {

TEST(SyntheticTest, AnotherPerformersReferenceMeshesAreNoOracle) {
  // Performer 0 is the generic performer (W_ER = the generating coefficients exactly); another
  // performer's meshes give a prior that is off by its own style, deterministic per seed, and
  // style 0 falls back to the generic fields.
  Fixture f;
  auto fitter = mapper::ExpressionJawFitter::Create(f.model, {}, {});
  ASSERT_TRUE(fitter.has_value());
  Eigen::MatrixXd want(51, 15);
  want << f.coeffs, f.truth.jaw.cast<double>();
  auto prior_of = [&](const ReferenceMeshes& m) {
    auto p = mapper::FitPrior(*fitter, m.neutral, m.blendshapes);
    EXPECT_TRUE(p.has_value());
    return p.has_value() ? p->w_er : Eigen::MatrixXd();
  };
  auto p1 = PerformerReferenceMeshes(f.model, f.truth, 1);
  auto p1_again = PerformerReferenceMeshes(f.model, f.truth, 1);
  auto p2 = PerformerReferenceMeshes(f.model, f.truth, 2);
  auto p0 = PerformerReferenceMeshes(f.model, f.truth, 5, 0.0);
  ASSERT_TRUE(p1.has_value() && p1_again.has_value() && p2.has_value() && p0.has_value());
  EXPECT_EQ(p1->blendshapes, p1_again->blendshapes);
  EXPECT_NE(p1->blendshapes, p2->blendshapes);
  const Eigen::MatrixXd w1 = prior_of(*p1);
  const double rel = (w1 - want).norm() / want.norm();
  EXPECT_GT(rel, 0.05) << "another performer's prior should not equal the generating map";
  EXPECT_LT(rel, 1.0) << "but should still resemble it";
  EXPECT_LT((prior_of(*p0) - want).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_FALSE(PerformerReferenceMeshes(f.model, f.truth, 1, -1.0).has_value());
}

}  // namespace
}  // namespace splatcast::dataset
