#include <splatcast/mapper/regressor.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <Eigen/Cholesky>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/core/check.h>
#include <splatcast/core/log.h>
#include <splatcast/formats/array_file.h>

namespace splatcast::mapper {
namespace {

constexpr int kIn = arkit::kNumMapped;
constexpr int kMaxKnn = 16;
constexpr int kMaxHidden = 512;
constexpr int kMaxMlpLayers = 8;  // hidden layers

using MatrixXfR = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MatrixXdR = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

bool AllFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }

formats::NpyArray Bytes(std::string_view s) {
  std::vector<uint8_t> v(s.begin(), s.end());
  return formats::NpyArray::FromUInt8(v, {int64_t(v.size())});
}

formats::NpyArray Scalar(double v) { return formats::NpyArray::FromDouble({&v, 1}, {}); }

formats::NpyArray Mat(const Eigen::MatrixXd& m) {
  MatrixXdR r = m;
  return formats::NpyArray::FromDouble({r.data(), size_t(r.size())},
                                       {int64_t(m.rows()), int64_t(m.cols())});
}
formats::NpyArray Mat(const MatrixXfR& m) {
  return formats::NpyArray::FromFloat({m.data(), size_t(m.size())},
                                      {int64_t(m.rows()), int64_t(m.cols())});
}
formats::NpyArray Vec(const Eigen::VectorXd& v) {
  return formats::NpyArray::FromDouble({v.data(), size_t(v.size())}, {int64_t(v.size())});
}
formats::NpyArray Vec(const Eigen::VectorXf& v) {
  return formats::NpyArray::FromFloat({v.data(), size_t(v.size())}, {int64_t(v.size())});
}

std::string InputNames() {
  std::string s;
  for (int i = 0; i < kIn; ++i) {
    if (i) s.push_back(',');
    s.append(arkit::Names()[i]);
  }
  return s;
}

Result<std::string> ReadString(const formats::ArrayFile& f, const std::string& key) {
  SPLATCAST_ASSIGN_OR_RETURN(const formats::NpyArray* a, f.Get(key));
  if (a->dtype != formats::DType::kUInt8 || a->shape.size() != 1) {
    return MakeError(ErrorCode::kParse, fmt::format("{}: key '{}': expected a uint8 string, got "
                                                    "{} {}", f.source(), key,
                                                    formats::DTypeDescr(a->dtype),
                                                    a->ShapeString()));
  }
  return std::string(a->bytes.begin(), a->bytes.end());
}

Result<double> ReadScalar(const formats::ArrayFile& f, const std::string& key) {
  SPLATCAST_ASSIGN_OR_RETURN(const formats::NpyArray* a, f.Get(key));
  if (a->NumElements() != 1) {
    return MakeError(ErrorCode::kParse, fmt::format("{}: key '{}': expected a scalar, got {}",
                                                    f.source(), key, a->ShapeString()));
  }
  return a->ToDouble()[0];
}

Result<Eigen::MatrixXd> ReadMat(const formats::ArrayFile& f, const std::string& key, int64_t rows,
                                int64_t cols) {
  SPLATCAST_ASSIGN_OR_RETURN(const formats::NpyArray* a, f.GetShaped(key, {rows, cols}));
  std::vector<double> v = a->ToDouble();
  Eigen::MatrixXd m = Eigen::Map<const MatrixXdR>(v.data(), a->shape[0], a->shape[1]);
  if (!m.allFinite()) {
    return MakeError(ErrorCode::kParse,
                     fmt::format("{}: key '{}' has non-finite values", f.source(), key));
  }
  return m;
}

Result<Eigen::VectorXd> ReadVec(const formats::ArrayFile& f, const std::string& key, int64_t n) {
  SPLATCAST_ASSIGN_OR_RETURN(std::vector<double> v, f.Doubles(key, {n}));
  Eigen::VectorXd out = Eigen::Map<const Eigen::VectorXd>(v.data(), Eigen::Index(v.size()));
  if (!out.allFinite()) {
    return MakeError(ErrorCode::kParse,
                     fmt::format("{}: key '{}' has non-finite values", f.source(), key));
  }
  return out;
}

}  // namespace

const char* ToString(Method method) {
  switch (method) {
    case Method::kRidge: return "rr";
    case Method::kRidgeEr: return "rr+er";
    case Method::kKnn: return "knn";
    case Method::kMlp: return "mlp";
  }
  return "?";
}

std::optional<Method> ParseMethod(std::string_view name) {
  std::string n(name);
  for (char& c : n) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (n == "rr" || n == "ridge") return Method::kRidge;
  if (n == "rr+er" || n == "rrer" || n == "rr-er" || n == "er") return Method::kRidgeEr;
  if (n == "knn") return Method::kKnn;
  if (n == "mlp") return Method::kMlp;
  return std::nullopt;
}

Status TrainOptions::Validate() const {
  auto bad = [](std::string m) { return MakeError(ErrorCode::kInvalidArgument, std::move(m)); };
  if (!(alpha >= 0) || !std::isfinite(alpha)) return bad(fmt::format("alpha must be >= 0, got {}", alpha));
  if (!(lambda >= 0) || !std::isfinite(lambda)) return bad(fmt::format("lambda must be >= 0, got {}", lambda));
  if (method == Method::kRidge && alpha == 0 && !intercept) {
    // Allowed (plain least squares) but needs X'X invertible; checked at solve time.
  }
  if (knn_k < 1 || knn_k > kMaxKnn) return bad(fmt::format("knn k must be in [1, {}], got {}", kMaxKnn, knn_k));
  if (mlp_hidden.empty() || mlp_hidden.size() > size_t(kMaxMlpLayers)) {
    return bad(fmt::format("mlp needs 1 to {} hidden layers, got {}", kMaxMlpLayers,
                           mlp_hidden.size()));
  }
  for (int h : mlp_hidden) {
    if (h < 1 || h > kMaxHidden) {
      return bad(fmt::format("mlp hidden size must be in [1, {}], got {}", kMaxHidden, h));
    }
  }
  if (mlp_max_epochs < 1) return bad("mlp max epochs must be >= 1");
  if (mlp_batch < 1) return bad("mlp batch must be >= 1");
  if (!(mlp_learning_rate > 0)) return bad("mlp learning rate must be > 0");
  if (!(mlp_validation_fraction >= 0 && mlp_validation_fraction < 1)) {
    return bad("mlp validation fraction must be in [0, 1)");
  }
  if (mlp_patience < 1) return bad("mlp patience must be >= 1");
  return Ok();
}

std::string TrainOptions::Label() const {
  switch (method) {
    case Method::kRidge: return "RR";
    case Method::kRidgeEr: return "RR+ER";
    case Method::kKnn: return fmt::format("KNN (k={})", knn_k);
    case Method::kMlp: return fmt::format("MLP ({})", fmt::join(mlp_hidden, "-"));
  }
  return "?";
}

Result<Regressor> Regressor::Fit(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                                 const TrainOptions& options, const Eigen::MatrixXd& w_er) {
  SPLATCAST_RETURN_IF_ERROR(options.Validate());
  auto bad = [](std::string m) { return MakeError(ErrorCode::kInvalidArgument, std::move(m)); };
  if (x.rows() == 0) return bad("empty training set (T = 0)");
  if (x.cols() != kIn) return bad(fmt::format("X has {} columns, expected 51", x.cols()));
  if (y.rows() != x.rows()) {
    return bad(fmt::format("X has T = {} frames but Y has T = {}", x.rows(), y.rows()));
  }
  if (y.cols() < 4) return bad(fmt::format("Y has {} columns, expected E + 3 >= 4", y.cols()));
  if (!AllFinite(x)) return bad("X has non-finite values");
  if (!AllFinite(y)) return bad("Y has non-finite values");
  Regressor r;
  r.options_ = options;
  r.num_outputs_ = int(y.cols());
  if (options.method == Method::kRidgeEr) {
    if (w_er.rows() != kIn || w_er.cols() != y.cols()) {
      return bad(fmt::format("RR+ER needs W_ER of shape (51, {}), got ({}, {})", y.cols(),
                             w_er.rows(), w_er.cols()));
    }
    if (!AllFinite(w_er)) return bad("W_ER has non-finite values");
    r.w_er_ = w_er;
  }
  switch (options.method) {
    case Method::kRidge:
    case Method::kRidgeEr: SPLATCAST_RETURN_IF_ERROR(r.FitLinear(x, y)); break;
    case Method::kKnn: r.FitKnn(x, y); break;
    case Method::kMlp: r.FitMlp(x, y); break;
  }
  return r;
}

Regressor Regressor::FromLinear(const Eigen::MatrixXd& w, const Eigen::VectorXd& b, Method method) {
  SPLATCAST_CHECK(w.rows() == kIn && b.size() == w.cols()) << "bad linear model shape";
  Regressor r;
  r.options_.method = method;
  r.options_.lambda = 0;
  r.num_outputs_ = int(w.cols());
  r.w_ = w;
  r.b_ = b;
  r.wt_f_ = w.transpose().cast<float>();
  r.b_f_ = b.cast<float>();
  return r;
}

Status Regressor::FitLinear(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  const double t = double(x.rows());
  const double lambda = options_.method == Method::kRidgeEr ? options_.lambda : 0.0;
  Eigen::RowVectorXd xm = Eigen::RowVectorXd::Zero(kIn);
  Eigen::RowVectorXd ym = Eigen::RowVectorXd::Zero(y.cols());
  Eigen::MatrixXd a(kIn, kIn), rhs(kIn, y.cols());
  if (options_.intercept) {
    xm = x.colwise().mean();
    ym = y.colwise().mean();
    Eigen::MatrixXd xc = x.rowwise() - xm;
    a.noalias() = xc.transpose() * xc;
    rhs.noalias() = xc.transpose() * (y.rowwise() - ym);
  } else {
    a.setZero();
    a.selfadjointView<Eigen::Lower>().rankUpdate(x.transpose());
    a = a.selfadjointView<Eigen::Lower>();
    rhs.noalias() = x.transpose() * y;
  }
  a /= t;
  rhs /= t;
  a.diagonal().array() += options_.alpha + lambda;
  if (lambda > 0) rhs += lambda * w_er_;
  Eigen::LLT<Eigen::MatrixXd> llt(a);
  if (llt.info() != Eigen::Success) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "X'X/T + (alpha + lambda) I is not positive definite: use alpha > 0");
  }
  w_ = llt.solve(rhs);
  b_ = (ym - xm * w_).transpose();
  wt_f_ = w_.transpose().cast<float>();
  b_f_ = b_.cast<float>();
  return Ok();
}

void Regressor::FitKnn(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  knn_x_ = x.cast<float>();
  knn_y_ = y.cast<float>();
}

void Regressor::FitMlp(const Eigen::MatrixXd& x_in, const Eigen::MatrixXd& y_in) {
  const int d = num_outputs_;
  // Layer widths: 51 -> hidden[0] -> ... -> hidden[L-1] -> D; ReLU after every hidden layer,
  // linear output.
  std::vector<int> widths{kIn};
  for (int h : options_.mlp_hidden) widths.push_back(h);
  widths.push_back(d);
  const size_t layers = widths.size() - 1;
  std::mt19937_64 rng(options_.seed);
  // Outputs are standardised so that expression and jaw columns weigh alike in the loss.
  Eigen::VectorXd ym = y_in.colwise().mean().transpose();
  Eigen::VectorXd ys = ((y_in.rowwise() - ym.transpose()).array().square().colwise().mean())
                           .sqrt()
                           .transpose();
  for (Eigen::Index i = 0; i < ys.size(); ++i) ys(i) = std::max(ys(i), 1e-8);
  y_mean_ = ym.cast<float>();
  y_std_ = ys.cast<float>();
  MatrixXfR xs = x_in.cast<float>();
  MatrixXfR yst = ((y_in.rowwise() - ym.transpose()).array().rowwise() / ys.transpose().array())
                      .matrix()
                      .cast<float>();
  // Seeded train/validation split.
  const Eigen::Index n = xs.rows();
  std::vector<Eigen::Index> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  Eigen::Index n_val = Eigen::Index(std::floor(options_.mlp_validation_fraction * double(n)));
  if (n - n_val < 1) n_val = 0;
  std::vector<Eigen::Index> train(perm.begin() + n_val, perm.end());
  std::vector<Eigen::Index> val(perm.begin(), perm.begin() + n_val);
  auto gather = [](const MatrixXfR& m, const std::vector<Eigen::Index>& rows) {
    MatrixXfR out(Eigen::Index(rows.size()), m.cols());
    for (size_t i = 0; i < rows.size(); ++i) out.row(Eigen::Index(i)) = m.row(rows[i]);
    return out;
  };
  MatrixXfR xv = gather(xs, val), yv = gather(yst, val);
  // He-uniform initialisation for the ReLU layers, Glorot-uniform for the linear output layer.
  mlp_w_.assign(layers, MatrixXfR());
  mlp_b_.assign(layers, Eigen::VectorXf());
  for (size_t l = 0; l < layers; ++l) {
    const int fan_in = widths[l], fan_out = widths[l + 1];
    const double limit = l + 1 < layers ? std::sqrt(6.0 / fan_in) : std::sqrt(6.0 / (fan_in + fan_out));
    std::uniform_real_distribution<float> u(float(-limit), float(limit));
    mlp_w_[l].resize(fan_in, fan_out);
    for (Eigen::Index i = 0; i < mlp_w_[l].size(); ++i) mlp_w_[l].data()[i] = u(rng);
    mlp_b_[l] = Eigen::VectorXf::Zero(fan_out);
  }
  // Adam state.
  std::vector<MatrixXfR> m_w(layers), v_w(layers);
  std::vector<Eigen::VectorXf> m_b(layers), v_b(layers);
  for (size_t l = 0; l < layers; ++l) {
    m_w[l] = v_w[l] = MatrixXfR::Zero(widths[l], widths[l + 1]);
    m_b[l] = v_b[l] = Eigen::VectorXf::Zero(widths[l + 1]);
  }
  const float lr = float(options_.mlp_learning_rate), beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  const float l2 = float(options_.mlp_l2);
  int step = 0;
  auto adam = [&](auto& p, auto& m, auto& v, const auto& g) {
    m = beta1 * m + (1 - beta1) * g;
    v = beta2 * v + (1 - beta2) * g.cwiseProduct(g);
    const float c1 = 1 - std::pow(beta1, float(step)), c2 = 1 - std::pow(beta2, float(step));
    p.array() -= lr * (m.array() / c1) / ((v.array() / c2).sqrt() + eps);
  };
  // acts[0] = input, acts[l + 1] = output of layer l (after ReLU for hidden layers).
  std::vector<MatrixXfR> acts(layers + 1);
  auto forward = [&](const MatrixXfR& xb) -> const MatrixXfR& {
    acts[0] = xb;
    for (size_t l = 0; l < layers; ++l) {
      acts[l + 1] = (acts[l] * mlp_w_[l]).rowwise() + mlp_b_[l].transpose();
      if (l + 1 < layers) acts[l + 1] = acts[l + 1].cwiseMax(0.f);
    }
    return acts[layers];
  };
  auto loss = [&](const MatrixXfR& xb, const MatrixXfR& yb) {
    const MatrixXfR& out = forward(xb);
    return double((out - yb).squaredNorm()) / double(std::max<Eigen::Index>(1, yb.size()));
  };
  std::vector<MatrixXfR> best_w = mlp_w_;
  std::vector<Eigen::VectorXf> best_b = mlp_b_;
  double best = std::numeric_limits<double>::infinity();
  int since_best = 0;
  const int batch = std::min<int>(options_.mlp_batch, int(train.size()));
  MatrixXfR xb, yb, g, g_w;
  Eigen::VectorXf g_b;
  for (int epoch = 0; epoch < options_.mlp_max_epochs; ++epoch) {
    std::shuffle(train.begin(), train.end(), rng);
    for (size_t start = 0; start < train.size(); start += size_t(batch)) {
      const size_t end = std::min(train.size(), start + size_t(batch));
      const Eigen::Index bsz = Eigen::Index(end - start);
      xb.resize(bsz, kIn);
      yb.resize(bsz, d);
      for (Eigen::Index i = 0; i < bsz; ++i) {
        xb.row(i) = xs.row(train[start + size_t(i)]);
        yb.row(i) = yst.row(train[start + size_t(i)]);
      }
      forward(xb);
      // d(mean squared error / 2)/d out, then back through the layers.
      g = (acts[layers] - yb) / float(bsz);
      ++step;
      for (size_t l = layers; l-- > 0;) {
        g_w = acts[l].transpose() * g + l2 * mlp_w_[l] / float(train.size()) * float(bsz);
        g_b = g.colwise().sum().transpose();
        if (l > 0) {
          // ReLU derivative: acts[l] > 0 exactly where the pre-activation was > 0.
          g = (g * mlp_w_[l].transpose()).cwiseProduct((acts[l].array() > 0.f).cast<float>().matrix());
        }
        adam(mlp_w_[l], m_w[l], v_w[l], g_w);
        adam(mlp_b_[l], m_b[l], v_b[l], g_b);
      }
    }
    mlp_epochs_ = epoch + 1;
    if (options_.progress) options_.progress(mlp_epochs_, options_.mlp_max_epochs);
    // Early stopping on the validation loss (on the training loss when there is no split).
    const double score = n_val > 0 ? loss(xv, yv) : loss(xs, yst);
    if (score < best - 1e-5) {
      best = score;
      since_best = 0;
      best_w = mlp_w_;
      best_b = mlp_b_;
    } else if (++since_best >= options_.mlp_patience) {
      break;
    }
  }
  mlp_w_ = std::move(best_w);
  mlp_b_ = std::move(best_b);
  mlp_best_val_ = best;
}

std::vector<int> Regressor::mlp_layer_widths() const {
  std::vector<int> w;
  if (mlp_w_.empty()) return w;
  w.push_back(int(mlp_w_.front().rows()));
  for (const auto& m : mlp_w_) w.push_back(int(m.cols()));
  return w;
}

Eigen::MatrixXd Regressor::Predict(const Eigen::MatrixXd& x) const {
  SPLATCAST_CHECK(x.cols() == kIn) << "Predict expects 51 columns, got " << x.cols();
  switch (options_.method) {
    case Method::kRidge:
    case Method::kRidgeEr: return (x * w_).rowwise() + b_.transpose();
    case Method::kMlp: {
      MatrixXfR out = x.cast<float>();
      for (size_t l = 0; l < mlp_w_.size(); ++l) {
        out = (out * mlp_w_[l]).rowwise() + mlp_b_[l].transpose();
        if (l + 1 < mlp_w_.size()) out = out.cwiseMax(0.f);
      }
      out = (out.array().rowwise() * y_std_.transpose().array()).rowwise() +
            y_mean_.transpose().array();
      return out.cast<double>();
    }
    case Method::kKnn: {
      Eigen::MatrixXd y(x.rows(), num_outputs_);
      std::vector<float> row(num_outputs_);
      for (Eigen::Index t = 0; t < x.rows(); ++t) {
        Eigen::Matrix<float, 1, kIn> xf = x.row(t).cast<float>();
        PredictOne(xf.data(), row.data());
        for (int j = 0; j < num_outputs_; ++j) y(t, j) = row[j];
      }
      return y;
    }
  }
  return {};
}

void Regressor::PredictOne(const float* x, float* y) const {
  const int d = num_outputs_;
  switch (options_.method) {
    case Method::kRidge:
    case Method::kRidgeEr: {
      for (int j = 0; j < d; ++j) {
        float acc = b_f_[j];
        const float* w = wt_f_.data() + Eigen::Index(j) * kIn;
        for (int i = 0; i < kIn; ++i) acc += w[i] * x[i];
        y[j] = acc;
      }
      return;
    }
    case Method::kMlp: {
      // Two ping-pong buffers; the input is read in place.
      float buf[2][kMaxHidden];
      const float* in = x;
      int in_w = kIn;
      for (size_t l = 0; l < mlp_w_.size(); ++l) {
        const int out_w = int(mlp_w_[l].cols());
        const bool last = l + 1 == mlp_w_.size();
        float* out = last ? y : buf[l % 2];
        for (int k = 0; k < out_w; ++k) out[k] = mlp_b_[l][k];
        for (int i = 0; i < in_w; ++i) {
          const float a = in[i];
          if (a == 0.f) continue;
          const float* w = mlp_w_[l].data() + Eigen::Index(i) * out_w;
          for (int k = 0; k < out_w; ++k) out[k] += a * w[k];
        }
        if (!last) {
          for (int k = 0; k < out_w; ++k) out[k] = std::max(out[k], 0.f);
        }
        in = out;
        in_w = out_w;
      }
      for (int j = 0; j < d; ++j) y[j] = y[j] * y_std_[j] + y_mean_[j];
      return;
    }
    case Method::kKnn: {
      const int k = std::min<int>(options_.knn_k, int(knn_x_.rows()));
      float best_d[kMaxKnn];
      Eigen::Index best_i[kMaxKnn];
      int count = 0;
      for (Eigen::Index n = 0; n < knn_x_.rows(); ++n) {
        const float* r = knn_x_.data() + n * kIn;
        float dist = 0.f;
        for (int i = 0; i < kIn; ++i) {
          const float diff = r[i] - x[i];
          dist += diff * diff;
        }
        if (count < k || dist < best_d[count - 1]) {
          int pos = count < k ? count++ : count - 1;
          while (pos > 0 && best_d[pos - 1] > dist) {
            best_d[pos] = best_d[pos - 1];
            best_i[pos] = best_i[pos - 1];
            --pos;
          }
          best_d[pos] = dist;
          best_i[pos] = n;
        }
      }
      for (int j = 0; j < d; ++j) y[j] = 0.f;
      for (int c = 0; c < count; ++c) {
        const float* r = knn_y_.data() + best_i[c] * d;
        for (int j = 0; j < d; ++j) y[j] += r[j];
      }
      for (int j = 0; j < d; ++j) y[j] /= float(std::max(count, 1));
      return;
    }
  }
}

Status Regressor::Save(const std::filesystem::path& path) const {
  formats::ArrayFile f(path.string());
  f.Set("method", Bytes(ToString(options_.method)));
  f.Set("alpha", Scalar(options_.alpha));
  f.Set("lambda", Scalar(options_.lambda));
  f.Set("intercept", Scalar(options_.intercept ? 1.0 : 0.0));
  f.Set("input_names", Bytes(InputNames()));
  f.Set("num_expr", Scalar(num_expr()));
  switch (options_.method) {
    case Method::kRidge:
    case Method::kRidgeEr:
      f.Set("W", Mat(w_));
      f.Set("b", Vec(b_));
      if (w_er_.size() > 0) f.Set("W_er", Mat(w_er_));
      break;
    case Method::kKnn:
      f.Set("knn_k", Scalar(options_.knn_k));
      f.Set("knn_x", Mat(knn_x_));
      f.Set("knn_y", Mat(knn_y_));
      break;
    case Method::kMlp:
      for (size_t l = 0; l < mlp_w_.size(); ++l) {
        f.Set(fmt::format("mlp_w{}", l + 1), Mat(mlp_w_[l]));
        f.Set(fmt::format("mlp_b{}", l + 1), Vec(mlp_b_[l]));
      }
      f.Set("y_mean", Vec(y_mean_));
      f.Set("y_std", Vec(y_std_));
      f.Set("seed", Scalar(double(options_.seed)));
      break;
  }
  return formats::WriteNpz(path.string(), f, /*compress=*/options_.method == Method::kKnn);
}

Result<Regressor> Regressor::Load(const std::filesystem::path& path) {
  SPLATCAST_ASSIGN_OR_RETURN(formats::ArrayFile f, formats::ReadNpz(path.string()));
  const std::string src = path.string();
  auto bad = [&](std::string m) { return MakeError(ErrorCode::kParse, src + ": " + m); };
  SPLATCAST_ASSIGN_OR_RETURN(std::string method_name, ReadString(f, "method"));
  auto method = ParseMethod(method_name);
  if (!method) return bad(fmt::format("key 'method': unknown method '{}'", method_name));
  Regressor r;
  r.options_.method = *method;
  SPLATCAST_ASSIGN_OR_RETURN(r.options_.alpha, ReadScalar(f, "alpha"));
  SPLATCAST_ASSIGN_OR_RETURN(r.options_.lambda, ReadScalar(f, "lambda"));
  SPLATCAST_ASSIGN_OR_RETURN(double intercept, ReadScalar(f, "intercept"));
  r.options_.intercept = intercept != 0;
  SPLATCAST_ASSIGN_OR_RETURN(double num_expr, ReadScalar(f, "num_expr"));
  if (!(num_expr >= 1 && num_expr <= 4096)) return bad(fmt::format("key 'num_expr': {} out of range", num_expr));
  const int d = int(num_expr) + 3;
  r.num_outputs_ = d;
  // Input columns may be stored in any order: permute them into canonical order.
  SPLATCAST_ASSIGN_OR_RETURN(std::string names, ReadString(f, "input_names"));
  std::vector<int> perm;  // perm[stored column] = canonical index
  {
    size_t pos = 0;
    while (pos <= names.size()) {
      size_t comma = names.find(',', pos);
      std::string name = names.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
      auto idx = arkit::IndexOf(name);
      if (!idx || *idx >= kIn) {
        return bad(fmt::format("key 'input_names': '{}' is not one of the 51 mapped blendshapes", name));
      }
      perm.push_back(*idx);
      if (comma == std::string::npos) break;
      pos = comma + 1;
    }
    std::vector<int> sorted = perm;
    std::sort(sorted.begin(), sorted.end());
    if (perm.size() != size_t(kIn) || std::unique(sorted.begin(), sorted.end()) != sorted.end()) {
      return bad(fmt::format("key 'input_names': expected 51 distinct names, got {}", perm.size()));
    }
  }
  auto permute_rows = [&](const Eigen::MatrixXd& m) {
    Eigen::MatrixXd out(m.rows(), m.cols());
    for (int i = 0; i < kIn; ++i) out.row(perm[i]) = m.row(i);
    return out;
  };
  switch (*method) {
    case Method::kRidge:
    case Method::kRidgeEr: {
      SPLATCAST_ASSIGN_OR_RETURN(Eigen::MatrixXd w, ReadMat(f, "W", kIn, d));
      SPLATCAST_ASSIGN_OR_RETURN(r.b_, ReadVec(f, "b", d));
      r.w_ = permute_rows(w);
      if (f.Has("W_er")) {
        SPLATCAST_ASSIGN_OR_RETURN(Eigen::MatrixXd wer, ReadMat(f, "W_er", kIn, d));
        r.w_er_ = permute_rows(wer);
      }
      r.wt_f_ = r.w_.transpose().cast<float>();
      r.b_f_ = r.b_.cast<float>();
      break;
    }
    case Method::kKnn: {
      SPLATCAST_ASSIGN_OR_RETURN(double k, ReadScalar(f, "knn_k"));
      if (!(k >= 1 && k <= kMaxKnn)) return bad(fmt::format("key 'knn_k': {} out of range", k));
      r.options_.knn_k = int(k);
      SPLATCAST_ASSIGN_OR_RETURN(Eigen::MatrixXd kx, ReadMat(f, "knn_x", -1, kIn));
      SPLATCAST_ASSIGN_OR_RETURN(Eigen::MatrixXd ky, ReadMat(f, "knn_y", kx.rows(), d));
      if (kx.rows() == 0) return bad("key 'knn_x': empty training set");
      Eigen::MatrixXd kxc(kx.rows(), kIn);
      for (int i = 0; i < kIn; ++i) kxc.col(perm[i]) = kx.col(i);
      r.knn_x_ = kxc.cast<float>();
      r.knn_y_ = ky.cast<float>();
      break;
    }
    case Method::kMlp: {
      // Layers mlp_w1/mlp_b1 ... mlp_wN/mlp_bN, N >= 2 (files with one hidden layer, written
      // before the two-hidden-layer MLP, load as they are).
      int64_t in_w = kIn;
      r.options_.mlp_hidden.clear();
      for (int l = 1;; ++l) {
        const std::string wk = fmt::format("mlp_w{}", l), bk = fmt::format("mlp_b{}", l);
        if (!f.Has(wk)) break;
        if (l > kMaxMlpLayers + 1) return bad(fmt::format("more than {} MLP layers", kMaxMlpLayers + 1));
        SPLATCAST_ASSIGN_OR_RETURN(Eigen::MatrixXd w, ReadMat(f, wk, in_w, -1));
        const int64_t out_w = w.cols();
        if (out_w < 1 || out_w > kMaxHidden) {
          return bad(fmt::format("key '{}': width {} out of range", wk, out_w));
        }
        SPLATCAST_ASSIGN_OR_RETURN(Eigen::VectorXd b, ReadVec(f, bk, out_w));
        r.mlp_w_.push_back((l == 1 ? permute_rows(w) : w).cast<float>());
        r.mlp_b_.push_back(b.cast<float>());
        in_w = out_w;
      }
      if (r.mlp_w_.size() < 2) return bad("an MLP needs keys mlp_w1, mlp_b1, mlp_w2, mlp_b2");
      if (in_w != d) {
        return bad(fmt::format("the last MLP layer has {} outputs, expected {}", in_w, d));
      }
      for (size_t l = 0; l + 1 < r.mlp_w_.size(); ++l) {
        r.options_.mlp_hidden.push_back(int(r.mlp_w_[l].cols()));
      }
      SPLATCAST_ASSIGN_OR_RETURN(Eigen::VectorXd ym, ReadVec(f, "y_mean", d));
      SPLATCAST_ASSIGN_OR_RETURN(Eigen::VectorXd ys, ReadVec(f, "y_std", d));
      r.y_mean_ = ym.cast<float>();
      r.y_std_ = ys.cast<float>();
      if (f.Has("seed")) {
        SPLATCAST_ASSIGN_OR_RETURN(double seed, ReadScalar(f, "seed"));
        r.options_.seed = uint64_t(seed);
      }
      break;
    }
  }
  return r;
}

}  // namespace splatcast::mapper
