// Mesh metrics of a mapping, computed on FLAME meshes of the subject (identity fixed, zero head
// pose) built from predicted and ground-truth [psi, theta_jaw]. Formulas: docs/metrics.md.
//
//   MVE   mean over frames of the maximum per-vertex L2 error                  (metres)
//   MeanVE mean over frames and vertices of the per-vertex L2 error            (metres)
//   FDD   upper-face dynamics deviation, signed as CodeTalker defines it: mean over upper-face
//         vertices of std_t |v_gt - v0| - std_t |v_pred - v0|                  (metres)
//         (> 0: the prediction's upper face moves less than the ground truth's)
//   FDD-abs the same mean of the absolute per-vertex difference (our earlier "FDD")
//   MSI   motion smoothness index, the paper's: 1 / variance of vertex acceleration, with
//         a = (v_{t+1} - 2 v_t + v_{t-1}) fps^2 in mm/s^2 and the variance taken per vertex over
//         time and averaged over vertices (s^4/mm^2; higher = smoother; +inf for zero variance)
//   accel ratio: sum |a_pred| / sum |a_gt| (1 = as much acceleration as the ground truth)
//   Disentanglement: under single-blendshape activation, the share of vertex motion outside the
//         blendshape's own region, averaged over the 51 blendshapes (0 = perfectly local)
#pragma once

#include <vector>

#include <Eigen/Core>

#include <splatcast/core/result.h>
#include <splatcast/mapper/flame_fit.h>
#include <splatcast/mapper/regressor.h>

namespace splatcast::mapper {

struct MeshMetrics {
  double mve = 0;
  double mean_ve = 0;
  double fdd = 0;            // signed (CodeTalker)
  double fdd_abs = 0;        // mean |per-vertex difference|
  double accel_var = 0;      // prediction: mean per-vertex variance of acceleration, mm^2/s^4
  double accel_var_gt = 0;   // the same on the ground truth
  double msi = 0;            // 1 / accel_var, s^4/mm^2 (+inf when accel_var == 0)
  double msi_gt = 0;         // 1 / accel_var_gt
  double accel_ratio = 0;    // sum |a_pred| / sum |a_gt| (0 when the ground truth is still)
  double expr_rmse = 0;      // over all expression coefficients
  double jaw_rmse_deg = 0;   // jaw axis-angle error, degrees
  std::vector<double> per_frame_max;  // the quantity MVE averages, per frame
};

class MeshEvaluator {
 public:
  // `fitter` supplies the subject's identity and the restricted forward pass. `upper_face` and
  // `regions` (V_r x 51, V_r <= V, 1 inside a blendshape's region) come from the model's ground
  // truth; pass an empty mask / matrix to skip FDD / disentanglement. `num_vertices` limits the
  // evaluated vertices (0 = all, e.g. 5023 to leave the teeth out).
  MeshEvaluator(const ExpressionJawFitter& fitter, std::vector<bool> upper_face,
                Eigen::MatrixXf regions, int num_vertices = 0);

  // y (T, E+3) each; T >= 1; `fps` > 0 is the frame rate (MSI's acceleration is per s^2). With
  // T < 3 there is no acceleration: accel_var = 0 and MSI = +inf.
  Result<MeshMetrics> Evaluate(const Eigen::MatrixXd& y_pred, const Eigen::MatrixXd& y_true,
                               double fps) const;
  // The disentanglement score of a model (see above); needs regions.
  Result<double> Disentanglement(const Regressor& model) const;
  // The same score for 51 given outputs, row b = the response to unit blendshape b minus the
  // response to zero input (e.g. W_ER itself or the ground-truth fit of the reference meshes).
  Result<double> DisentanglementOfRows(const Eigen::MatrixXd& rows) const;

 private:
  Eigen::VectorXd Mesh(const Eigen::VectorXd& y) const;

  const ExpressionJawFitter* fitter_;
  std::vector<bool> upper_face_;
  Eigen::MatrixXf regions_;
  int num_vertices_;
};

// MSI from a variance: 1 / var, +inf when var <= 0 (no variation of acceleration at all).
double MsiFromVariance(double accel_var);

// Upper-face mask from region masks: union of the eye and brow blendshapes' regions
// (eyeBlink..eyeWide both sides, browDown, browInnerUp, browOuterUp).
std::vector<bool> UpperFaceFromRegions(const Eigen::MatrixXf& regions);

}  // namespace splatcast::mapper
