#include <splatcast/mapper/metrics.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include <splatcast/arkit/blendshapes.h>

namespace splatcast::mapper {

std::vector<bool> UpperFaceFromRegions(const Eigen::MatrixXf& regions) {
  std::vector<bool> mask(size_t(regions.rows()), false);
  for (int b = 0; b < arkit::kNumMapped && b < regions.cols(); ++b) {
    const bool upper = b <= 13 || (b >= 41 && b <= 45);  // eye* and brow* (canonical order)
    if (!upper) continue;
    for (Eigen::Index v = 0; v < regions.rows(); ++v) {
      if (regions(v, b) > 0.5f) mask[size_t(v)] = true;
    }
  }
  return mask;
}

MeshEvaluator::MeshEvaluator(const ExpressionJawFitter& fitter, std::vector<bool> upper_face,
                             Eigen::MatrixXf regions, int num_vertices)
    : fitter_(&fitter),
      upper_face_(std::move(upper_face)),
      regions_(std::move(regions)),
      num_vertices_(num_vertices > 0 ? std::min(num_vertices, fitter.NumVertices())
                                     : fitter.NumVertices()) {}

Eigen::VectorXd MeshEvaluator::Mesh(const Eigen::VectorXd& y) const {
  const int e = fitter_->NumExpr();
  return fitter_->PoseJaw(fitter_->Shaped(y.head(e)), y.tail<3>());
}

double MsiFromVariance(double accel_var) {
  return accel_var > 0 ? 1.0 / accel_var : std::numeric_limits<double>::infinity();
}

Result<MeshMetrics> MeshEvaluator::Evaluate(const Eigen::MatrixXd& y_pred,
                                            const Eigen::MatrixXd& y_true, double fps) const {
  if (!(fps > 0) || !std::isfinite(fps)) {
    return MakeError(ErrorCode::kInvalidArgument, fmt::format("fps must be > 0, got {}", fps));
  }
  const int e = fitter_->NumExpr();
  if (y_pred.rows() != y_true.rows() || y_pred.cols() != y_true.cols()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     fmt::format("prediction is ({}, {}), ground truth ({}, {})", y_pred.rows(),
                                 y_pred.cols(), y_true.rows(), y_true.cols()));
  }
  if (y_true.rows() == 0) return MakeError(ErrorCode::kInvalidArgument, "no frames to evaluate");
  if (y_true.cols() != e + 3) {
    return MakeError(ErrorCode::kInvalidArgument,
                     fmt::format("outputs have {} columns, the model needs E + 3 = {}",
                                 y_true.cols(), e + 3));
  }
  const Eigen::Index t = y_true.rows();
  const int nv = num_vertices_;
  const Eigen::VectorXd& v0 = fitter_->IdentityVertices();
  const bool fdd = !upper_face_.empty();
  // Running sums per vertex for the displacement norms' standard deviations.
  Eigen::VectorXd s_gt = Eigen::VectorXd::Zero(nv), s2_gt = s_gt, s_pr = s_gt, s2_pr = s_gt;
  Eigen::VectorXd prev_gt[2], prev_pr[2];
  double acc_gt = 0, acc_pr = 0;
  Eigen::Index acc_n = 0;
  // Per vertex, running sums of the acceleration vector and of its squared norm (mm/s^2).
  Eigen::MatrixXd a_sum_gt = Eigen::MatrixXd::Zero(3, nv), a_sum_pr = a_sum_gt;
  Eigen::VectorXd a_sq_gt = Eigen::VectorXd::Zero(nv), a_sq_pr = a_sq_gt;
  const double to_mm_s2 = 1e3 * fps * fps;
  MeshMetrics m;
  m.per_frame_max.resize(size_t(t));
  double sum_mean = 0;
  for (Eigen::Index f = 0; f < t; ++f) {
    Eigen::VectorXd gt = Mesh(y_true.row(f).transpose()).head(3 * nv);
    Eigen::VectorXd pr = Mesh(y_pred.row(f).transpose()).head(3 * nv);
    double mx = 0, mean = 0;
    for (int v = 0; v < nv; ++v) {
      const double err = (gt.segment<3>(3 * v) - pr.segment<3>(3 * v)).norm();
      mx = std::max(mx, err);
      mean += err;
      if (fdd && upper_face_[size_t(v)]) {
        const double dg = (gt.segment<3>(3 * v) - v0.segment<3>(3 * v)).norm();
        const double dp = (pr.segment<3>(3 * v) - v0.segment<3>(3 * v)).norm();
        s_gt(v) += dg;
        s2_gt(v) += dg * dg;
        s_pr(v) += dp;
        s2_pr(v) += dp * dp;
      }
    }
    m.per_frame_max[size_t(f)] = mx;
    m.mve += mx;
    sum_mean += mean / nv;
    if (f >= 2) {
      for (int v = 0; v < nv; ++v) {
        const Eigen::Vector3d ag = to_mm_s2 * (gt.segment<3>(3 * v) - 2 * prev_gt[1].segment<3>(3 * v) +
                                               prev_gt[0].segment<3>(3 * v));
        const Eigen::Vector3d ap = to_mm_s2 * (pr.segment<3>(3 * v) - 2 * prev_pr[1].segment<3>(3 * v) +
                                               prev_pr[0].segment<3>(3 * v));
        acc_gt += ag.norm();
        acc_pr += ap.norm();
        a_sum_gt.col(v) += ag;
        a_sum_pr.col(v) += ap;
        a_sq_gt(v) += ag.squaredNorm();
        a_sq_pr(v) += ap.squaredNorm();
      }
      ++acc_n;
    }
    prev_gt[0] = std::move(prev_gt[1]);
    prev_gt[1] = std::move(gt);
    prev_pr[0] = std::move(prev_pr[1]);
    prev_pr[1] = std::move(pr);
  }
  m.mve /= double(t);
  m.mean_ve = sum_mean / double(t);
  if (fdd) {
    double sum = 0, sum_abs = 0;
    int count = 0;
    for (int v = 0; v < nv && size_t(v) < upper_face_.size(); ++v) {
      if (!upper_face_[size_t(v)]) continue;
      auto sd = [&](double s, double s2) {
        const double mu = s / double(t);
        return std::sqrt(std::max(0.0, s2 / double(t) - mu * mu));
      };
      const double diff = sd(s_gt(v), s2_gt(v)) - sd(s_pr(v), s2_pr(v));
      sum += diff;
      sum_abs += std::abs(diff);
      ++count;
    }
    m.fdd = count > 0 ? sum / count : 0;
    m.fdd_abs = count > 0 ? sum_abs / count : 0;
  }
  // Variance over time of each vertex's acceleration vector (E|a - mean a|^2, population),
  // averaged over the vertices. A variance below 1e-12 of the mean squared acceleration is
  // rounding (e.g. exactly constant acceleration computed through the skinning) and counts as 0.
  if (acc_n > 0) {
    const double n = double(acc_n);
    auto variance = [&](const Eigen::MatrixXd& a_sum, const Eigen::VectorXd& a_sq) {
      double var = 0;
      for (int v = 0; v < nv; ++v) var += std::max(0.0, a_sq(v) / n - (a_sum.col(v) / n).squaredNorm());
      var /= nv;
      const double second_moment = a_sq.sum() / n / nv;
      return var <= 1e-12 * second_moment ? 0.0 : var;
    };
    m.accel_var_gt = variance(a_sum_gt, a_sq_gt);
    m.accel_var = variance(a_sum_pr, a_sq_pr);
  }
  m.msi = MsiFromVariance(m.accel_var);
  m.msi_gt = MsiFromVariance(m.accel_var_gt);
  m.accel_ratio = (acc_n > 0 && acc_gt > 0) ? acc_pr / acc_gt : 0;
  m.expr_rmse = std::sqrt((y_pred.leftCols(e) - y_true.leftCols(e)).array().square().mean());
  m.jaw_rmse_deg = std::sqrt((y_pred.rightCols(3) - y_true.rightCols(3)).rowwise().squaredNorm().mean()) *
                   180.0 / std::numbers::pi;
  return m;
}

Result<double> MeshEvaluator::DisentanglementOfRows(const Eigen::MatrixXd& rows) const {
  if (regions_.size() == 0) {
    return MakeError(ErrorCode::kInvalidArgument, "disentanglement needs the blendshape regions");
  }
  const int e = fitter_->NumExpr();
  if (rows.rows() != arkit::kNumMapped || rows.cols() != e + 3) {
    return MakeError(ErrorCode::kInvalidArgument,
                     fmt::format("expected (51, {}) responses, got ({}, {})", e + 3, rows.rows(),
                                 rows.cols()));
  }
  const int nv = std::min<int>(num_vertices_, int(regions_.rows()));
  const Eigen::VectorXd base = Mesh(Eigen::VectorXd::Zero(e + 3)).head(3 * nv);
  double total = 0;
  int counted = 0;
  for (int b = 0; b < arkit::kNumMapped; ++b) {
    const Eigen::VectorXd mesh = Mesh(rows.row(b).transpose()).head(3 * nv);
    double inside = 0, all = 0;
    for (int v = 0; v < nv; ++v) {
      const double d = (mesh.segment<3>(3 * v) - base.segment<3>(3 * v)).norm();
      all += d;
      inside += double(std::clamp(regions_(v, b), 0.f, 1.f)) * d;
    }
    if (all <= 0) continue;  // a blendshape that moves nothing has no share to measure
    total += (all - inside) / all;
    ++counted;
  }
  return counted > 0 ? total / counted : 0.0;
}

Result<double> MeshEvaluator::Disentanglement(const Regressor& model) const {
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(arkit::kNumMapped + 1, arkit::kNumMapped);
  for (int b = 0; b < arkit::kNumMapped; ++b) x(b, b) = 1.0;
  Eigen::MatrixXd y = model.Predict(x);
  Eigen::MatrixXd rows = y.topRows(arkit::kNumMapped).rowwise() - y.row(arkit::kNumMapped);
  return DisentanglementOfRows(rows);
}

}  // namespace splatcast::mapper
