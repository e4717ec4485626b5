// ARKit -> FLAME regressors: x in R^51 (mapped ARKit weights, canonical order) to
// y = [psi (E expression coefficients), theta_jaw (3)] in R^(E+3).
//
//   RR     ridge, closed form:      (X'X/T + alpha I) W = X'Y/T
//   RR+ER  ridge with the expression-regularization prior W_ER (51 x (E+3)), closed form:
//                                   (X'X/T + (alpha + lambda) I) W = X'Y/T + lambda W_ER
//          (lambda = 0 gives RR; lambda -> inf gives W_ER)
//   KNN    k nearest neighbours in x (Euclidean), uniform average of their y (k = 3)
//   MLP    the paper's: one network with two hidden ReLU layers, 51 -> 32 -> 64 -> E+3 (linear
//          output), Adam, seeded, early stopping on a held-out split (`mlp_hidden` sets other
//          depths and widths)
//
// With `intercept`, X and Y are centred first and y = x W + b with b = mean(Y) - mean(X) W; the
// prior applies to W only. A model trained on several subjects is simply trained on their
// concatenated frames.
//
// Model file (.npz, one per model): method (utf-8 bytes), alpha, lambda, intercept, input_names
// (comma-separated Swift names: the order of the 51 input columns), num_expr, and the method's
// matrices: W (51,D) and b (D) for RR/RR+ER (plus W_er when trained with a prior), knn_k, knn_x,
// knn_y for KNN, mlp_w1 (51,H1), mlp_b1, mlp_w2 (H1,H2), mlp_b2, ..., mlp_wN (H_{N-1},D), mlp_bN,
// y_mean, y_std for the MLP (files with one hidden layer, N = 2, still load).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include <splatcast/core/result.h>

namespace splatcast::mapper {

enum class Method { kRidge, kRidgeEr, kKnn, kMlp };
// "rr", "rr+er", "knn", "mlp".
const char* ToString(Method method);
std::optional<Method> ParseMethod(std::string_view name);

struct TrainOptions {
  Method method = Method::kRidgeEr;
  double alpha = 0.1;       // ridge strength (the paper's default)
  double lambda = 1.0;      // ER strength (the paper's default)
  bool intercept = false;
  int knn_k = 3;
  std::vector<int> mlp_hidden = {32, 64};  // hidden layer widths, input side first (the paper's)
  int mlp_max_epochs = 200;
  int mlp_batch = 200;
  double mlp_learning_rate = 1e-3;
  double mlp_l2 = 1e-4;               // weight decay on the weights (not biases)
  double mlp_validation_fraction = 0.1;
  int mlp_patience = 10;              // epochs without validation improvement before stopping
  uint64_t seed = 0;
  // Called after every MLP epoch with (epochs done, max epochs); for progress bars.
  std::function<void(int, int)> progress;

  Status Validate() const;
  // "RR", "RR+ER", "KNN (k=3)", "MLP (32-64)": the label used in tables.
  std::string Label() const;
};

class Regressor {
 public:
  Regressor() = default;

  // x (T, 51), y (T, D), D >= 4. `w_er` (51, D) is required for RR+ER and ignored otherwise.
  // kInvalidArgument for empty data, mismatched T, wrong widths or non-finite values.
  static Result<Regressor> Fit(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                               const TrainOptions& options,
                               const Eigen::MatrixXd& w_er = Eigen::MatrixXd());
  // A linear model from a given matrix (e.g. W_ER alone as a baseline).
  static Regressor FromLinear(const Eigen::MatrixXd& w, const Eigen::VectorXd& b,
                              Method method = Method::kRidgeEr);

  Eigen::MatrixXd Predict(const Eigen::MatrixXd& x) const;  // (T, D)
  // One frame, allocation-free for every method (KNN keeps k <= 16, MLP layers <= 512 wide).
  // `x` has 51 values, `y` D values.
  void PredictOne(const float* x, float* y) const;

  Status Save(const std::filesystem::path& path) const;
  static Result<Regressor> Load(const std::filesystem::path& path);

  Method method() const { return options_.method; }
  const TrainOptions& options() const { return options_; }
  int num_outputs() const { return num_outputs_; }
  int num_expr() const { return num_outputs_ - 3; }
  bool is_linear() const {
    return options_.method == Method::kRidge || options_.method == Method::kRidgeEr;
  }
  // Linear models: y = x W + b.
  const Eigen::MatrixXd& weights() const { return w_; }
  const Eigen::VectorXd& bias() const { return b_; }
  const Eigen::MatrixXd& prior() const { return w_er_; }
  // MLP: epochs run and the best validation loss (standardised MSE).
  int mlp_epochs() const { return mlp_epochs_; }
  double mlp_best_validation() const { return mlp_best_val_; }
  // MLP: the width of every layer, input and output included ({51, 32, 64, D} for the paper's).
  std::vector<int> mlp_layer_widths() const;

 private:
  using MatrixXfR = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  Status FitLinear(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y);
  void FitKnn(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y);
  void FitMlp(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y);

  TrainOptions options_;
  int num_outputs_ = 0;
  // Linear.
  Eigen::MatrixXd w_;     // (51, D)
  Eigen::VectorXd b_;     // (D)
  Eigen::MatrixXd w_er_;  // (51, D) or empty
  MatrixXfR wt_f_;        // (D, 51) float copy for PredictOne
  Eigen::VectorXf b_f_;
  // KNN.
  MatrixXfR knn_x_;       // (N, 51)
  MatrixXfR knn_y_;       // (N, D)
  // MLP (float).
  std::vector<MatrixXfR> mlp_w_;        // layer l: (in_l, out_l); 51 -> H1 -> ... -> D
  std::vector<Eigen::VectorXf> mlp_b_;  // layer l: (out_l)
  Eigen::VectorXf y_mean_, y_std_;
  int mlp_epochs_ = 0;
  double mlp_best_val_ = 0;
};

}  // namespace splatcast::mapper
