#include <splatcast/dataset/synthetic.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/arkit/orders.h>
#include <splatcast/core/check.h>
#include <splatcast/core/progress.h>
#include <splatcast/formats/obj.h>
#include <splatcast/mapper/flame_fit.h>

namespace splatcast::dataset {
namespace {

constexpr int kB = arkit::kNumMapped;

int I(std::string_view name) {
  auto i = arkit::IndexOf(name);
  SPLATCAST_CHECK(i.has_value() && *i < kB) << name;
  return *i;
}

// Streams derived from one seed never overlap: (seed, purpose) -> generator.
std::mt19937_64 Rng(uint64_t seed, uint64_t purpose) {
  std::seed_seq seq{uint32_t(seed), uint32_t(seed >> 32), uint32_t(purpose), 0x5eedu};
  return std::mt19937_64(seq);
}

// Adds amp * raised-cosine bump centred at c (seconds) with half-width w to column `ch`.
void Bump(Eigen::MatrixXd& a, int ch, double c, double w, double amp, double fps) {
  const Eigen::Index t0 = std::max<Eigen::Index>(0, Eigen::Index(std::floor((c - w) * fps)));
  const Eigen::Index t1 = std::min<Eigen::Index>(a.rows() - 1, Eigen::Index(std::ceil((c + w) * fps)));
  for (Eigen::Index t = t0; t <= t1; ++t) {
    const double x = (double(t) / fps - c) / w;
    if (std::abs(x) >= 1) continue;
    a(t, ch) += amp * 0.5 * (1 + std::cos(std::numbers::pi * x));
  }
}

// A plateau: smooth rise over `edge`, hold, smooth fall.
void Plateau(Eigen::MatrixXd& a, int ch, double start, double dur, double amp, double fps) {
  const double edge = std::min(0.25, dur / 3);
  const Eigen::Index t0 = std::max<Eigen::Index>(0, Eigen::Index(start * fps));
  const Eigen::Index t1 = std::min<Eigen::Index>(a.rows() - 1, Eigen::Index((start + dur) * fps));
  for (Eigen::Index t = t0; t <= t1; ++t) {
    const double s = double(t) / fps - start;
    double e = 1;
    if (s < edge) e = 0.5 - 0.5 * std::cos(std::numbers::pi * s / edge);
    if (s > dur - edge) e = 0.5 - 0.5 * std::cos(std::numbers::pi * (dur - s) / edge);
    a(t, ch) += amp * std::clamp(e, 0.0, 1.0);
  }
}

std::array<float, 3> AxisAngle(double pitch, double yaw) {
  auto r = arkit::RotationFromEuler({float(pitch), float(yaw), 0.f});
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> m = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data());
  Eigen::AngleAxisd aa{Eigen::Matrix3d(m)};
  Eigen::Vector3d v = aa.axis() * aa.angle();
  if (!v.allFinite()) v.setZero();
  return {float(v.x()), float(v.y()), float(v.z())};
}

// A performer's way of performing every blendshape: gains, a power law, and its own displacement
// field per blendshape (the model's field, spatially modulated, rotated, with some of the most
// overlapping neighbour dragged along). Draws from `rng` in a fixed order.
struct Style {
  Eigen::VectorXd gain, gamma, jaw_gain;
  Eigen::MatrixXd personal;  // 3V x 51
};

Style MakeStyle(const flame::FlameModel& model, const ArkitTruth& truth, double st,
                std::mt19937_64& rng) {
  const Eigen::Index vf = truth.fields.rows() / 3;
  const int v = model.NumVertices();
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> n(0, 1);
  auto uni = [&](double lo, double hi) { return lo + (hi - lo) * u(rng); };
  Style s;
  s.gain.resize(kB);
  s.gamma.resize(kB);
  s.jaw_gain.resize(kB);
  Eigen::MatrixXd personal = Eigen::MatrixXd::Zero(3 * v, kB);
  for (int b = 0; b < kB; ++b) {
    s.gain(b) = 1 + st * uni(-0.3, 0.3);
    s.gamma(b) = std::exp(st * uni(-0.25, 0.25));
    s.jaw_gain(b) = 1 + st * uni(-0.2, 0.2);
    Eigen::Vector3d k(n(rng), n(rng), n(rng));
    k *= 2 * std::numbers::pi / uni(0.04, 0.1) / k.norm();
    const double phase = uni(0, 2 * std::numbers::pi);
    Eigen::Vector3d axis(n(rng), n(rng), n(rng));
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(st * uni(0, 12) * std::numbers::pi / 180, axis.normalized()).toRotationMatrix();
    for (Eigen::Index i = 0; i < vf; ++i) {
      const Eigen::Vector3d p = model.v_template.segment<3>(3 * i).cast<double>();
      const double m = 1 + st * 0.35 * std::sin(k.dot(p) + phase);
      personal.block<3, 1>(3 * i, b) = rot * (m * truth.fields.block<3, 1>(3 * i, b).cast<double>());
    }
  }
  // Each blendshape drags some of the neighbour whose region overlaps it most.
  Eigen::MatrixXd overlap = truth.regions.cast<double>().transpose() * truth.regions.cast<double>();
  s.personal = personal;
  for (int b = 0; b < kB; ++b) {
    overlap(b, b) = -1;
    Eigen::Index nb = 0;
    overlap.row(b).maxCoeff(&nb);
    if (overlap(b, nb) > 0) s.personal.col(b) += st * uni(0.05, 0.2) * personal.col(nb);
  }
  return s;
}

}  // namespace

Result<ArkitTruth> ArkitTruthFromModel(const flame::FlameModel& model) {
  auto get = [&](const char* key) -> Result<const formats::NpyArray*> {
    auto it = model.extras.find(key);
    if (it == model.extras.end()) {
      return MakeError(ErrorCode::kNotFound,
                       fmt::format("model has no '{}' (the procedural head's ground truth; make "
                                   "one with `splatcast synth model`)", key));
    }
    return &it->second;
  };
  ArkitTruth t;
  SPLATCAST_ASSIGN_OR_RETURN(const formats::NpyArray* f, get("arkit_fields"));
  if (f->shape.size() != 3 || f->shape[0] != kB || f->shape[2] != 3 ||
      f->shape[1] > model.NumVertices()) {
    return MakeError(ErrorCode::kParse, fmt::format("key 'arkit_fields': expected (51, V, 3), got {}",
                                                    f->ShapeString()));
  }
  const int64_t v = f->shape[1];
  std::vector<float> fv = f->ToFloat();
  t.fields.resize(3 * v, kB);
  for (int b = 0; b < kB; ++b) {
    for (int64_t i = 0; i < 3 * v; ++i) t.fields(i, b) = fv[size_t(b * 3 * v + i)];
  }
  SPLATCAST_ASSIGN_OR_RETURN(const formats::NpyArray* j, get("arkit_jaw"));
  if (j->shape != std::vector<int64_t>{kB, 3}) {
    return MakeError(ErrorCode::kParse, fmt::format("key 'arkit_jaw': expected (51, 3), got {}", j->ShapeString()));
  }
  std::vector<float> jv = j->ToFloat();
  for (int b = 0; b < kB; ++b) {
    for (int k = 0; k < 3; ++k) t.jaw(b, k) = jv[size_t(3 * b + k)];
  }
  SPLATCAST_ASSIGN_OR_RETURN(const formats::NpyArray* r, get("arkit_regions"));
  if (r->shape != std::vector<int64_t>{kB, v}) {
    return MakeError(ErrorCode::kParse, fmt::format("key 'arkit_regions': expected (51, {}), got {}", v,
                                                    r->ShapeString()));
  }
  std::vector<float> rv = r->ToFloat();
  t.regions.resize(v, kB);
  for (int b = 0; b < kB; ++b) {
    for (int64_t i = 0; i < v; ++i) t.regions(i, b) = rv[size_t(b * v + i)];
  }
  if (!t.fields.allFinite() || !t.regions.allFinite()) {
    return MakeError(ErrorCode::kParse, "arkit ground truth has non-finite values");
  }
  return t;
}

Performance GeneratePerformance(int frames, double fps, uint64_t seed) {
  auto rng = Rng(seed, 1);
  std::uniform_real_distribution<double> u(0, 1);
  auto uni = [&](double lo, double hi) { return lo + (hi - lo) * u(rng); };
  auto expo = [&](double mean) { return -mean * std::log(1 - u(rng)); };
  const double dur = frames / fps;
  Performance p;
  p.activation = Eigen::MatrixXd::Zero(frames, kB);
  p.gaze = Eigen::MatrixXd::Zero(frames, 2);
  Eigen::MatrixXd& a = p.activation;
  // Blinks (both eyes; sometimes a wink).
  for (double t = expo(3.0); t < dur; t += 0.4 + expo(3.0)) {
    const double w = uni(0.08, 0.15), amp = uni(0.85, 1.0);
    const bool wink = u(rng) < 0.08;
    const bool left = u(rng) < 0.5;
    Bump(a, I("eyeBlinkLeft"), t, w, wink && !left ? 0.15 : amp, fps);
    Bump(a, I("eyeBlinkRight"), t, w, wink && left ? 0.15 : amp, fps);
  }
  // Speech: syllables with visemes, in segments separated by silence.
  struct Viseme {
    std::vector<std::pair<const char*, double>> channels;
  };
  const std::vector<Viseme> visemes = {
      {{{"jawOpen", 0.5}, {"mouthLowerDownLeft", 0.3}, {"mouthLowerDownRight", 0.3}, {"mouthUpperUpLeft", 0.15}, {"mouthUpperUpRight", 0.15}}},
      {{{"jawOpen", 0.3}, {"mouthFunnel", 0.6}, {"mouthPucker", 0.3}}},
      {{{"jawOpen", 0.15}, {"mouthPucker", 0.7}, {"mouthFunnel", 0.3}}},
      {{{"jawOpen", 0.2}, {"mouthStretchLeft", 0.4}, {"mouthStretchRight", 0.4}, {"mouthSmileLeft", 0.15}, {"mouthSmileRight", 0.15}}},
      {{{"mouthClose", 0.4}, {"mouthPressLeft", 0.5}, {"mouthPressRight", 0.5}, {"mouthRollLower", 0.2}, {"jawOpen", 0.05}}},
      {{{"mouthRollLower", 0.5}, {"mouthUpperUpLeft", 0.2}, {"mouthUpperUpRight", 0.2}, {"jawOpen", 0.1}}},
      {{{"jawOpen", 0.35}, {"mouthShrugUpper", 0.2}, {"mouthLowerDownLeft", 0.15}, {"mouthLowerDownRight", 0.15}}},
  };
  for (double t = uni(0.5, 2); t < dur;) {
    const double seg_end = std::min(dur, t + uni(2, 6));
    const double loud = uni(0.6, 1.2);
    while (t < seg_end) {
      const double syl = uni(0.15, 0.35);
      const Viseme& v = visemes[size_t(u(rng) * double(visemes.size())) % visemes.size()];
      const double s = loud * uni(0.7, 1.2);
      for (auto& [name, amp] : v.channels) Bump(a, I(name), t + syl / 2, syl * 0.6, amp * s, fps);
      t += syl;
    }
    t = seg_end + uni(1, 4);
  }
  // Smiles, with the cheek and eye squint and dimples real smiles bring.
  for (double t = expo(7.0); t < dur; t += 1 + expo(7.0)) {
    const double d = uni(1, 3.5), amp = uni(0.4, 1.0), asym = uni(-0.15, 0.15);
    Plateau(a, I("mouthSmileLeft"), t, d, amp * (1 + asym), fps);
    Plateau(a, I("mouthSmileRight"), t, d, amp * (1 - asym), fps);
    Plateau(a, I("cheekSquintLeft"), t, d, 0.6 * amp, fps);
    Plateau(a, I("cheekSquintRight"), t, d, 0.6 * amp, fps);
    Plateau(a, I("eyeSquintLeft"), t, d, 0.35 * amp, fps);
    Plateau(a, I("eyeSquintRight"), t, d, 0.35 * amp, fps);
    Plateau(a, I("mouthDimpleLeft"), t, d, 0.3 * amp, fps);
    Plateau(a, I("mouthDimpleRight"), t, d, 0.3 * amp, fps);
  }
  // Brow raises (with widened eyes) and frowns.
  for (double t = expo(6.0); t < dur; t += 0.5 + expo(6.0)) {
    const double d = uni(0.5, 2), amp = uni(0.4, 1.0);
    Plateau(a, I("browInnerUp"), t, d, amp, fps);
    Plateau(a, I("browOuterUpLeft"), t, d, 0.8 * amp * uni(0.8, 1.1), fps);
    Plateau(a, I("browOuterUpRight"), t, d, 0.8 * amp * uni(0.8, 1.1), fps);
    Plateau(a, I("eyeWideLeft"), t, d, 0.3 * amp, fps);
    Plateau(a, I("eyeWideRight"), t, d, 0.3 * amp, fps);
  }
  for (double t = expo(12.0); t < dur; t += 1 + expo(12.0)) {
    const double d = uni(1, 3), amp = uni(0.3, 0.8);
    Plateau(a, I("browDownLeft"), t, d, amp, fps);
    Plateau(a, I("browDownRight"), t, d, amp, fps);
    Plateau(a, I("mouthFrownLeft"), t, d, 0.5 * amp, fps);
    Plateau(a, I("mouthFrownRight"), t, d, 0.5 * amp, fps);
    if (u(rng) < 0.4) {
      Plateau(a, I("noseSneerLeft"), t, d, 0.4 * amp, fps);
      Plateau(a, I("noseSneerRight"), t, d, 0.4 * amp, fps);
    }
  }
  // Everything else, occasionally.
  for (const char* name : {"jawForward", "jawLeft", "jawRight", "mouthLeft", "mouthRight", "cheekPuff",
                           "mouthShrugLower", "mouthShrugUpper", "mouthRollUpper", "mouthDimpleLeft",
                           "mouthDimpleRight", "noseSneerLeft", "noseSneerRight", "mouthFrownLeft",
                           "mouthFrownRight", "mouthStretchLeft", "mouthStretchRight", "mouthClose"}) {
    for (double t = expo(12.0); t < dur; t += 1 + expo(12.0)) {
      Plateau(a, I(name), t, uni(0.5, 1.5), uni(0.2, 0.7), fps);
    }
  }
  // Gaze: fixations joined by quick saccades; the eyeLook channels follow it.
  double pitch = 0, yaw = 0, target_p = 0, target_y = 0, next = 0;
  for (int t = 0; t < frames; ++t) {
    const double s = t / fps;
    if (s >= next) {
      target_p = uni(-0.25, 0.3);
      target_y = uni(-0.45, 0.45);
      next = s + uni(0.5, 2.0);
    }
    pitch += 0.5 * (target_p - pitch);
    yaw += 0.5 * (target_y - yaw);
    p.gaze(t, 0) = pitch;
    p.gaze(t, 1) = yaw;
    // Positive yaw looks toward the subject's left: the left eye looks out, the right eye in.
    const double h = std::min(1.0, std::abs(yaw) / 0.5), v = std::min(1.0, std::abs(pitch) / 0.4);
    a(t, I(yaw > 0 ? "eyeLookOutLeft" : "eyeLookInLeft")) += h;
    a(t, I(yaw > 0 ? "eyeLookInRight" : "eyeLookOutRight")) += h;
    a(t, I(pitch > 0 ? "eyeLookDownLeft" : "eyeLookUpLeft")) += v;
    a(t, I(pitch > 0 ? "eyeLookDownRight" : "eyeLookUpRight")) += v;
  }
  a = a.cwiseMax(0.0).cwiseMin(1.0);
  return p;
}

Eigen::MatrixXd ObserveArkit(const Eigen::MatrixXd& activation, uint64_t seed) {
  auto rng = Rng(seed, 2);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> n(0, 1);
  // Cross-talk C (x = a C): ARKit's own couplings, then a few subject-specific ones.
  Eigen::MatrixXd c = Eigen::MatrixXd::Identity(kB, kB);
  auto leak = [&](const char* from, const char* to, double w) { c(I(from), I(to)) += w; };
  for (const char* side : {"Left", "Right"}) {
    auto s = [&](const char* base) { return std::string(base) + side; };
    leak(s("eyeBlink").c_str(), s("eyeLookDown").c_str(), 0.25);
    leak(s("eyeBlink").c_str(), s("eyeSquint").c_str(), 0.15);
    leak(s("eyeSquint").c_str(), s("eyeBlink").c_str(), 0.2);
    leak(s("mouthSmile").c_str(), s("mouthDimple").c_str(), 0.2);
    leak(s("cheekSquint").c_str(), s("eyeSquint").c_str(), 0.25);
    leak("jawOpen", s("mouthLowerDown").c_str(), 0.2);
    leak("browInnerUp", s("browOuterUp").c_str(), 0.25);
  }
  leak("jawOpen", "mouthClose", 0.08);
  leak("mouthFunnel", "mouthPucker", 0.3);
  leak("mouthPucker", "mouthFunnel", 0.25);
  // ARKit couples the two sides of symmetric shapes.
  for (int b = 0; b < kB; ++b) {
    std::string name(arkit::Names()[b]);
    for (auto [l, r] : {std::pair{"Left", "Right"}, std::pair{"Right", "Left"}}) {
      if (name.ends_with(l) && !name.starts_with("eyeLook") && !name.starts_with("jaw") &&
          name != "mouthLeft" && name != "mouthRight") {
        auto other = arkit::IndexOf(name.substr(0, name.size() - std::strlen(l)) + r);
        if (other && *other < kB) c(b, *other) += 0.15;
      }
    }
  }
  for (int i = 0; i < kB; ++i) {
    for (int j = 0; j < kB; ++j) {
      if (i != j && u(rng) < 0.03) c(i, j) += 0.04 * n(rng);
    }
  }
  Eigen::RowVectorXd gain(kB), bias = Eigen::RowVectorXd::Zero(kB);
  for (int j = 0; j < kB; ++j) gain(j) = 0.75 + 0.5 * u(rng);
  for (int k = 0; k < 12; ++k) bias(int(u(rng) * kB) % kB) += 0.08 * u(rng);
  bias(I("eyeLookDownLeft")) += 0.05 + 0.15 * u(rng);
  bias(I("eyeLookDownRight")) += bias(I("eyeLookDownLeft"));
  Eigen::MatrixXd x = ((activation * c).array().rowwise() * gain.array()).rowwise() + bias.array();
  // Temporally correlated jitter (AR(1), rho 0.8) plus white noise.
  Eigen::RowVectorXd ar = Eigen::RowVectorXd::Zero(kB);
  for (Eigen::Index t = 0; t < x.rows(); ++t) {
    for (int j = 0; j < kB; ++j) {
      ar(j) = 0.8 * ar(j) + 0.012 * n(rng);
      x(t, j) += ar(j) + 0.008 * n(rng);
    }
  }
  return x.cwiseMax(0.0).cwiseMin(1.0);
}

std::vector<float> SubjectShape(const flame::FlameModel& model, uint64_t seed) {
  auto rng = Rng(seed, 3);
  std::normal_distribution<float> n(0.f, 1.f);
  std::vector<float> shape(size_t(std::min(model.NumShape(), 100)));
  for (float& s : shape) s = n(rng);
  return shape;
}

Result<PairedDataset> GenerateSubject(const flame::FlameModel& model, const ArkitTruth& truth,
                                      const SyntheticOptions& o) {
  const Eigen::Index vf = truth.fields.rows() / 3;  // field vertices (no teeth)
  const int v = model.NumVertices();
  if (vf > v) return MakeError(ErrorCode::kInvalidArgument, "ground-truth fields have more vertices than the model");
  // Input: generated performance or a recording.
  Performance perf;
  Eigen::MatrixXd x;
  if (o.recording) {
    if (o.recording->empty()) return MakeError(ErrorCode::kInvalidArgument, "empty recording");
    perf.activation = WeightsMatrix(*o.recording);
    perf.gaze = Eigen::MatrixXd::Zero(perf.activation.rows(), 2);
    for (size_t t = 0; t < o.recording->size(); ++t) {
      const auto& f = (*o.recording)[t];
      if (f.has_eyes) {
        perf.gaze(Eigen::Index(t), 0) = 0.5 * (f.left_eye[0] + f.right_eye[0]);
        perf.gaze(Eigen::Index(t), 1) = 0.5 * (f.left_eye[1] + f.right_eye[1]);
      }
    }
    x = perf.activation;
  } else {
    if (o.frames < 3) return MakeError(ErrorCode::kInvalidArgument, "need at least 3 frames");
    perf = GeneratePerformance(o.frames, o.fps, o.seed);
    x = ObserveArkit(perf.activation, o.seed);
  }
  const Eigen::Index t_count = perf.activation.rows();

  // The subject's style.
  auto rng = Rng(o.seed, 4);
  std::normal_distribution<double> n(0, 1);
  Style style = MakeStyle(model, truth, o.style, rng);
  const Eigen::VectorXd& gain = style.gain;
  const Eigen::VectorXd& gamma = style.gamma;
  const Eigen::VectorXd& jaw_gain = style.jaw_gain;
  const Eigen::MatrixXd& personal = style.personal;
  const double st = o.style;
  struct Pair {
    int i, j;
    double k;
  };
  const std::vector<Pair> pairs = {
      {I("mouthSmileLeft"), I("jawOpen"), -0.35},  {I("mouthSmileRight"), I("jawOpen"), -0.35},
      {I("eyeBlinkLeft"), I("eyeSquintLeft"), -0.3}, {I("eyeBlinkRight"), I("eyeSquintRight"), -0.3},
      {I("mouthFunnel"), I("mouthPucker"), -0.3},    {I("browInnerUp"), I("browDownLeft"), -0.4},
      {I("browInnerUp"), I("browDownRight"), -0.4},  {I("jawOpen"), I("mouthFunnel"), 0.25},
  };
  const std::vector<float> shape = SubjectShape(model, o.seed);

  // The tracker: expression + jaw least squares on a random vertex subset.
  mapper::FitOptions fo;
  {
    std::vector<int> all(static_cast<size_t>(vf));
    for (int i = 0; i < int(vf); ++i) all[size_t(i)] = i;
    std::shuffle(all.begin(), all.end(), rng);
    all.resize(size_t(std::min<Eigen::Index>(o.fit_vertices, vf)));
    std::sort(all.begin(), all.end());
    fo.vertices = all;
    fo.max_iterations = 8;
    fo.step_tolerance = 1e-7;
    fo.expr_ridge_relative = o.tracker_ridge;
  }
  SPLATCAST_ASSIGN_OR_RETURN(auto fitter, mapper::ExpressionJawFitter::Create(model, shape, {}, fo));
  const int e = model.NumExpr();
  PairedDataset d = PairedDataset::Zeros(t_count, e);
  d.arkit = x;
  d.shape = Eigen::Map<const Eigen::VectorXf>(shape.data(), Eigen::Index(shape.size())).cast<double>();
  const Eigen::VectorXd& identity = fitter.IdentityVertices();
  Eigen::VectorXd noise_e = Eigen::VectorXd::Zero(e);
  Eigen::Vector3d noise_j = Eigen::Vector3d::Zero(), jaw_prev = Eigen::Vector3d::Zero();
  const double rho = 0.9, innov = std::sqrt(1 - rho * rho);
  std::unique_ptr<core::ProgressBar> bar;
  if (o.show_progress) bar = std::make_unique<core::ProgressBar>(fmt::format("subject {}", o.seed), t_count, "frames");
  Eigen::VectorXd w(kB);
  for (Eigen::Index t = 0; t < t_count; ++t) {
    const Eigen::RowVectorXd a = perf.activation.row(t);
    Eigen::Vector3d jaw = Eigen::Vector3d::Zero();
    for (int b = 0; b < kB; ++b) {
      w(b) = gain(b) * std::pow(std::max(a(b), 0.0), gamma(b));
      jaw += jaw_gain(b) * std::pow(std::max(a(b), 0.0), gamma(b)) * truth.jaw.row(b).transpose().cast<double>();
    }
    for (const Pair& p : pairs) {
      const double c = st * p.k * a(p.i) * a(p.j);
      w(p.i) += c;
      w(p.j) += c;
    }
    Eigen::VectorXd shaped = identity + personal * w;
    Eigen::VectorXd mesh = fitter.PoseJaw(shaped, jaw);
    SPLATCAST_ASSIGN_OR_RETURN(mapper::MeshFit fit, fitter.Fit({mesh.data(), size_t(mesh.size())}, jaw_prev));
    jaw_prev = fit.jaw;
    for (int k = 0; k < e; ++k) noise_e(k) = rho * noise_e(k) + innov * o.expr_noise * n(rng);
    for (int k = 0; k < 3; ++k) noise_j(k) = rho * noise_j(k) + innov * o.jaw_noise * n(rng);
    d.expr.row(t) = (fit.expr + noise_e).transpose();
    d.jaw_pose.row(t) = (fit.jaw + noise_j).transpose();
    auto l = AxisAngle(perf.gaze(t, 0), perf.gaze(t, 1));
    for (int k = 0; k < 3; ++k) d.eyes_pose(t, k) = d.eyes_pose(t, 3 + k) = l[size_t(k)];
    d.timestamp(t) = o.recording ? (*o.recording)[size_t(t)].timestamp_s - o.recording->front().timestamp_s
                                 : double(t) / o.fps;
    if (bar) bar->Advance();
  }
  return d;
}

Result<ReferenceMeshes> GenericReferenceMeshes(const flame::FlameModel& model, const ArkitTruth& truth) {
  const Eigen::Index vf = truth.fields.rows() / 3;
  SPLATCAST_ASSIGN_OR_RETURN(auto fitter, mapper::ExpressionJawFitter::Create(model, {}, {}));
  const Eigen::VectorXd& base = fitter.IdentityVertices();
  ReferenceMeshes r;
  r.neutral.assign(base.data(), base.data() + 3 * vf);
  for (int b = 0; b < kB; ++b) {
    Eigen::VectorXd shaped = base;
    shaped.head(3 * vf) += truth.fields.col(b).cast<double>();
    Eigen::VectorXd mesh = fitter.PoseJaw(shaped, truth.jaw.row(b).transpose().cast<double>());
    r.blendshapes.emplace_back(mesh.data(), mesh.data() + 3 * vf);
  }
  return r;
}

Result<ReferenceMeshes> PerformerReferenceMeshes(const flame::FlameModel& model,
                                                 const ArkitTruth& truth, uint64_t performer,
                                                 double style) {
  if (!(style >= 0) || !std::isfinite(style)) {
    return MakeError(ErrorCode::kInvalidArgument, fmt::format("style must be >= 0, got {}", style));
  }
  const Eigen::Index vf = truth.fields.rows() / 3;
  // The performer's own stream (purpose 7), so it never repeats a subject's style draws.
  auto rng = Rng(performer, 7);
  const Style st = MakeStyle(model, truth, style, rng);
  SPLATCAST_ASSIGN_OR_RETURN(auto fitter, mapper::ExpressionJawFitter::Create(model, {}, {}));
  const Eigen::VectorXd& base = fitter.IdentityVertices();
  ReferenceMeshes r;
  r.neutral.assign(base.data(), base.data() + 3 * vf);
  for (int b = 0; b < kB; ++b) {
    // Blendshape b at weight 1, performed the performer's way (gain^1 = gain for any power law).
    Eigen::VectorXd shaped = base;
    shaped.head(3 * vf) += st.gain(b) * st.personal.col(b).head(3 * vf);
    const Eigen::Vector3d jaw = st.jaw_gain(b) * truth.jaw.row(b).transpose().cast<double>();
    Eigen::VectorXd mesh = fitter.PoseJaw(shaped, jaw);
    r.blendshapes.emplace_back(mesh.data(), mesh.data() + 3 * vf);
  }
  return r;
}

Status WriteReferenceMeshes(const std::filesystem::path& dir, const flame::FlameModel& model,
                            const ReferenceMeshes& meshes) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return MakeError(ErrorCode::kIo, fmt::format("{}: cannot create: {}", dir.string(), ec.message()));
  const int64_t nv = int64_t(meshes.neutral.size() / 3);
  formats::ObjMesh mesh;
  for (Eigen::Index f = 0; f < model.faces.rows(); ++f) {
    if (model.faces.row(f).maxCoeff() >= nv) continue;  // teeth faces
    for (int k = 0; k < 3; ++k) mesh.faces.push_back(model.faces(f, k));
  }
  auto write = [&](const std::string& name, const std::vector<double>& v) -> Status {
    mesh.vertices.assign(v.begin(), v.end());
    return formats::WriteObj((dir / (name + ".obj")).string(), mesh);
  };
  SPLATCAST_RETURN_IF_ERROR(write("neutral", meshes.neutral));
  for (int b = 0; b < kB; ++b) SPLATCAST_RETURN_IF_ERROR(write(std::string(arkit::Names()[b]), meshes.blendshapes[size_t(b)]));
  return Ok();
}

Result<ReferenceMeshes> ReadReferenceMeshes(const std::filesystem::path& dir) {
  ReferenceMeshes r;
  std::filesystem::path neutral;
  for (const char* n : {"neutral.obj", "Neutral.obj", "Basis.obj"}) {
    if (std::filesystem::exists(dir / n)) {
      neutral = dir / n;
      break;
    }
  }
  if (neutral.empty()) {
    return MakeError(ErrorCode::kNotFound, fmt::format("{}: no neutral.obj (or Neutral.obj / Basis.obj)", dir.string()));
  }
  SPLATCAST_ASSIGN_OR_RETURN(formats::ObjMesh n, formats::ReadObj(neutral.string()));
  r.neutral.assign(n.vertices.begin(), n.vertices.end());
  for (int b = 0; b < kB; ++b) {
    const auto path = dir / (std::string(arkit::Names()[b]) + ".obj");
    SPLATCAST_ASSIGN_OR_RETURN(formats::ObjMesh m, formats::ReadObj(path.string()));
    if (m.vertices.size() != n.vertices.size()) {
      return MakeError(ErrorCode::kParse, fmt::format("{}: {} vertices, {} has {}", path.string(),
                                                      m.NumVertices(), neutral.string(), n.NumVertices()));
    }
    r.blendshapes.emplace_back(m.vertices.begin(), m.vertices.end());
  }
  return r;
}

}  // namespace splatcast::dataset
