// `splatcast train | eval | map | fit-prior` and `splatcast synth pairs | refmeshes`: the ARKit ->
// FLAME mapper's commands. The `synth` group is shared with cmd_synth.cpp: whichever registrar
// runs first creates it and the other looks it up (static-init order is unspecified), so both
// files use the same lookup-or-create helper; keep it that way when adding synth subcommands.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/avatar/animated_avatar.h>
#include <splatcast/avatar/avatar.h>
#include <splatcast/core/file.h>
#include <splatcast/core/log.h>
#include <splatcast/core/progress.h>
#include <splatcast/dataset/paired_dataset.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/dataset/synthetic.h>
#include <splatcast/flame/model.h>
#include <splatcast/image/metrics.h>
#include <splatcast/mapper/flame_fit.h>
#include <splatcast/mapper/frame_mapper.h>
#include <splatcast/mapper/metrics.h>
#include <splatcast/mapper/motion.h>
#include <splatcast/mapper/regressor.h>
#include <splatcast/render/renderer.h>
#include <splatcast/render/sequence_metrics.h>
#include <splatcast/scene/camera.h>
#include <splatcast/scene/thread_pool.h>

#include "command.h"

namespace splatcast::cli {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

CLI::App* SynthGroup(CLI::App& app) {
  const std::vector<CLI::App*> found =
      app.get_subcommands([](CLI::App* sub) { return sub->get_name() == "synth"; });
  if (!found.empty()) return found.front();
  auto* group = app.add_subcommand("synth", "Generate the procedural head, demo avatar and data");
  group->require_subcommand(1);
  return group;
}

// MLP hidden widths from "32-64" or "32,64" (input side first); empty on a malformed list.
std::vector<int> ParseHidden(const std::string& text) {
  std::vector<int> out;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t sep = text.find_first_of("-,", pos);
    const std::string part = text.substr(pos, sep == std::string::npos ? std::string::npos : sep - pos);
    char* end = nullptr;
    const long v = std::strtol(part.c_str(), &end, 10);
    if (part.empty() || *end != '\0' || v < 1 || v > 4096) return {};
    out.push_back(int(v));
    if (sep == std::string::npos) break;
    pos = sep + 1;
    if (pos == text.size()) return {};
  }
  return out;
}

struct MethodSpec {
  std::string name;  // as given: rr, rr+er, knn, mlp (the paper's 32-64), mlpH1-H2..., prior
  mapper::TrainOptions options;
  bool prior_only = false;
};

Result<std::vector<MethodSpec>> ParseMethods(const std::string& list, double alpha, double lambda,
                                             uint64_t seed) {
  std::vector<MethodSpec> out;
  size_t pos = 0;
  while (pos <= list.size()) {
    size_t comma = list.find(',', pos);
    std::string item = list.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    MethodSpec m;
    m.name = item;
    m.options.alpha = alpha;
    m.options.lambda = lambda;
    m.options.seed = seed;
    if (item == "prior" || item == "w_er") {
      m.prior_only = true;
    } else if (item.starts_with("mlp")) {
      m.options.method = mapper::Method::kMlp;
      // "mlp" is the paper's network (hidden 32 -> 64); "mlp128-128" etc. picks other layers.
      if (item.size() > 3) m.options.mlp_hidden = ParseHidden(item.substr(3));
      if (m.options.mlp_hidden.empty()) {
        return MakeError(ErrorCode::kInvalidArgument,
                         "bad MLP layers in '" + item + "' (e.g. mlp or mlp32-64)");
      }
    } else if (auto method = mapper::ParseMethod(item)) {
      m.options.method = *method;
    } else {
      return MakeError(ErrorCode::kInvalidArgument,
                       fmt::format("unknown method '{}' (rr, rr+er, knn, mlp, mlpH1-H2..., prior)", item));
    }
    out.push_back(m);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out;
}

Result<dataset::PairedDataset> ReadAll(const std::vector<std::string>& paths) {
  std::vector<dataset::PairedDataset> parts;
  for (const auto& p : paths) {
    SPLATCAST_ASSIGN_OR_RETURN(auto d, dataset::ReadPairedDataset(p));
    parts.push_back(std::move(d));
  }
  return dataset::Concatenate(parts);
}

// ---- train ---------------------------------------------------------------------------------

void RegisterTrain(CLI::App& app) {
  struct Args {
    std::vector<std::string> data;
    std::string method = "rr+er", prior, out;
    double alpha = 0.1, lambda = 1.0;
    bool intercept = false;
    std::string hidden = "32-64";
    int epochs = 200;
    uint64_t seed = 0;
  };
  auto a = std::make_shared<Args>();
  auto* sub = app.add_subcommand(
      "train", "Train an ARKit -> FLAME regressor on paired datasets (several = a generalised model)");
  sub->add_option("--data", a->data, "paired dataset .npz (arkit + FLAME keys); repeat to concatenate")
      ->required();
  sub->add_option("--method", a->method, "rr, rr+er, knn or mlp")->capture_default_str();
  sub->add_option("--prior", a->prior, "W_ER prior .npz from `splatcast fit-prior` (RR+ER)");
  sub->add_option("--alpha", a->alpha, "ridge strength")->capture_default_str();
  sub->add_option("--lambda", a->lambda, "ER strength")->capture_default_str();
  sub->add_flag("--intercept", a->intercept, "fit an intercept (centre X and Y)");
  sub->add_option("--hidden", a->hidden,
                  "MLP hidden layer widths, input side first (the paper's: 32-64)")
      ->capture_default_str();
  sub->add_option("--epochs", a->epochs, "MLP maximum epochs")->capture_default_str();
  sub->add_option("--seed", a->seed, "MLP seed")->capture_default_str();
  sub->add_option("--out", a->out, "model .npz to write")->required();
  SetAction(sub, [a] {
    auto method = mapper::ParseMethod(a->method);
    if (!method) return Fail("unknown --method '" + a->method + "' (rr, rr+er, knn, mlp)");
    auto data = ReadAll(a->data);
    if (!data) return Fail(data.error().ToString());
    mapper::TrainOptions o;
    o.method = *method;
    o.alpha = a->alpha;
    o.lambda = a->lambda;
    o.intercept = a->intercept;
    o.mlp_hidden = ParseHidden(a->hidden);
    if (o.mlp_hidden.empty()) return Fail("bad --hidden '" + a->hidden + "' (e.g. 32-64)");
    o.mlp_max_epochs = a->epochs;
    o.seed = a->seed;
    Eigen::MatrixXd w_er;
    if (o.method == mapper::Method::kRidgeEr) {
      if (a->prior.empty()) return Fail("rr+er needs --prior (make one with `splatcast fit-prior`)");
      auto p = mapper::ReadPrior(a->prior);
      if (!p) return Fail(p.error().ToString());
      w_er = *p;
    }
    std::unique_ptr<core::ProgressBar> bar;
    if (o.method == mapper::Method::kMlp) {
      bar = std::make_unique<core::ProgressBar>("train mlp", o.mlp_max_epochs, "epochs");
      o.progress = [&bar](int done, int) { bar->Set(done); };
    }
    const auto t0 = Clock::now();
    auto model = mapper::Regressor::Fit(data->arkit, data->Targets(), o, w_er);
    if (bar) bar->Finish();
    if (!model) return Fail(model.error().ToString());
    const double ms = MsSince(t0);
    if (auto s = model->Save(a->out); !s) return Fail(s.error().ToString());
    std::printf("trained %s on %lld frames in %.1f ms -> %s\n", o.Label().c_str(),
                static_cast<long long>(data->NumFrames()), ms, a->out.c_str());
    return 0;
  });
}

// ---- eval ----------------------------------------------------------------------------------

struct Row {
  std::string label;
  mapper::MeshMetrics metrics;   // frame-weighted over test subjects
  double disentanglement = 0;
  double train_ms = 0;
  double predict_fps = 0;
  Eigen::MatrixXd w;             // linear models: (51, D)
  bool images_only = false;      // a reference row with image metrics only (ground truth)
  // Rendered with --avatar: ISI (pair-weighted over test subjects), ITF (mean PSNR over the
  // pairs that differ, pooled), identical pairs (excluded from ITF), frames rendered.
  double isi = 0, itf_psnr_sum = 0;
  int distinct_pairs = 0, identical_pairs = 0;
  int rendered = 0;
  double Itf() const {
    return distinct_pairs > 0 ? itf_psnr_sum / distinct_pairs
                              : std::numeric_limits<double>::infinity();
  }
  double IdenticalShare() const {
    const int pairs = distinct_pairs + identical_pairs;
    return pairs > 0 ? double(identical_pairs) / pairs : 0.0;
  }
  double activity = 0;           // mean |expr| (L2) of the rendered frames: how much it moves
};

// ---- rendering for ISI / ITF -----------------------------------------------------------------

// The avatar posed with each method's predicted expression and jaw (other poses zero, so that
// only the mapping moves the image), rendered with the CPU renderer from the front.
struct AvatarRender {
  std::shared_ptr<flame::FlameModel> model;
  std::unique_ptr<avatar::AnimatedAvatar> animated;
  std::unique_ptr<scene::ThreadPool> pool;
  std::unique_ptr<render::Renderer> renderer;
  scene::Camera camera;
  int max_frames = 0;
};

Result<AvatarRender> MakeAvatarRender(const flame::FlameModel& model, const std::string& path,
                                      int size, float radius, int max_frames) {
  if (size < image::kSsimWindow || size > 4096)
    return MakeError(ErrorCode::kInvalidArgument, fmt::format("--render-size {} outside [11, 4096]", size));
  if (max_frames < 2)
    return MakeError(ErrorCode::kInvalidArgument, "--render-frames must be at least 2");
  AvatarRender ar;
  ar.model = std::make_shared<flame::FlameModel>(model);
  SPLATCAST_ASSIGN_OR_RETURN(avatar::Avatar av, avatar::Avatar::Load(path, model.NumFaces()));
  if (!av.bound())
    return MakeError(ErrorCode::kInvalidArgument, path + ": not a FLAME-bound avatar (no binding / flame_param.npz)");
  SPLATCAST_ASSIGN_OR_RETURN(ar.animated, avatar::AnimatedAvatar::Create(std::move(av), ar.model));
  ar.pool = std::make_unique<scene::ThreadPool>(0);
  ar.renderer = render::CreateCpuRenderer({.pool = ar.pool.get()});
  scene::OrbitCamera orbit;
  orbit.width = orbit.height = size;
  orbit.radius = radius;
  ar.camera = orbit.ToCamera();
  ar.max_frames = max_frames;
  return ar;
}

// Renders the first frames of y = [expr | jaw] (T, E + 3) and scores them; also the mean |expr|.
Result<render::SequenceStability> RenderSequence(AvatarRender& ar, const Eigen::MatrixXd& y,
                                                 double* activity) {
  const int e = int(y.cols()) - 3;
  const int frames = int(std::min<Eigen::Index>(y.rows(), ar.max_frames));
  std::vector<float> expr(size_t(std::max(0, e))), pose(15, 0.0f), translation(3, 0.0f);
  double act = 0;
  auto poser = [&](int t) -> Result<const scene::GaussianCloud*> {
    for (int k = 0; k < e; ++k) expr[size_t(k)] = float(y(t, k));
    for (int k = 0; k < 3; ++k) pose[6 + size_t(k)] = float(y(t, e + k));  // jaw
    act += y.row(t).head(e).norm();
    SPLATCAST_RETURN_IF_ERROR(ar.animated->SetFrame(expr, pose, translation, ar.pool.get()));
    return &ar.animated->cloud();
  };
  SPLATCAST_ASSIGN_OR_RETURN(auto st, render::RenderStability(*ar.renderer, ar.camera, {}, frames, poser));
  if (activity) *activity = act / double(frames);
  return st;
}

// Adds one test sequence's scores to a row, weighted by its pair count.
void AddStability(const render::SequenceStability& st, double activity, Row* row) {
  const double pairs = double(st.frames - 1), before = double(std::max(0, row->rendered - 1));
  const double w = pairs / (pairs + before);
  row->isi += w * (st.isi - row->isi);
  const int distinct = st.frames - 1 - st.identical_pairs;
  if (distinct > 0) row->itf_psnr_sum += st.itf * distinct;
  row->distinct_pairs += distinct;
  row->identical_pairs += st.identical_pairs;
  row->activity += w * (activity - row->activity);
  row->rendered += row->rendered == 0 ? st.frames : st.frames - 1;
}

std::string Svg(const Eigen::MatrixXd& m, const std::string& title, int cell = 4) {
  const double scale = std::max(1e-12, m.cwiseAbs().maxCoeff());
  std::string s = fmt::format(
      "<figure><figcaption>{} (max |w| = {:.3g}; red +, blue -; rows = 51 ARKit inputs, columns = "
      "100 expression + 3 jaw)</figcaption><svg xmlns='http://www.w3.org/2000/svg' width='{}' "
      "height='{}' shape-rendering='crispEdges'>",
      title, scale, m.cols() * cell, m.rows() * cell);
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      const double v = std::clamp(m(r, c) / scale, -1.0, 1.0);
      const int shade = int(255 * (1 - std::abs(v)));
      const std::string color = v >= 0 ? fmt::format("rgb(255,{},{})", shade, shade)
                                       : fmt::format("rgb({},{},255)", shade, shade);
      s += fmt::format("<rect x='{}' y='{}' width='{}' height='{}' fill='{}'/>", c * cell, r * cell,
                       cell, cell, color);
    }
  }
  return s + "</svg></figure>\n";
}

std::string ErrorPlot(const std::vector<Row>& rows, const std::string& title) {
  const int w = 900, h = 260;
  double ymax = 1e-9;
  size_t n = 0;
  for (const Row& r : rows) {
    for (double v : r.metrics.per_frame_max) ymax = std::max(ymax, v);
    n = std::max(n, r.metrics.per_frame_max.size());
  }
  static const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf"};
  std::string s = fmt::format("<figure><figcaption>{} (max per-vertex error per frame, mm; y max "
                              "{:.2f} mm)</figcaption><svg xmlns='http://www.w3.org/2000/svg' "
                              "width='{}' height='{}'><rect width='{}' height='{}' fill='white' "
                              "stroke='#ccc'/>",
                              title, ymax * 1e3, w, h + 20, w, h);
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& v = rows[i].metrics.per_frame_max;
    std::string pts;
    for (size_t t = 0; t < v.size(); ++t) {
      pts += fmt::format("{:.1f},{:.1f} ", double(t) * w / double(std::max<size_t>(1, n - 1)),
                         h - v[t] / ymax * (h - 5));
    }
    s += fmt::format("<polyline fill='none' stroke='{}' stroke-width='1' points='{}'/>",
                     kColors[i % 7], pts);
    s += fmt::format("<text x='{}' y='{}' font-size='11' fill='{}'>{}</text>", 5 + 110 * i, h + 15,
                     kColors[i % 7], rows[i].label);
  }
  return s + "</svg></figure>\n";
}

// MSI as tables print it: in units of 1e-4 s^4/mm^2 (the paper reports MSI x 1e-4), "inf"
// for a motion with no variation of acceleration.
std::string FormatMsi(double msi) {
  return std::isinf(msi) ? std::string("inf") : fmt::format("{:.4g}", msi / 1e-4);
}

std::string FormatItf(const Row& r) {
  return std::isinf(r.Itf()) ? std::string("inf") : fmt::format("{:.2f}", r.Itf());
}

std::string MarkdownTable(const std::vector<Row>& rows, bool images, bool timing) {
  std::string s =
      "| Method | MVE (mm) | mean VE (mm) | FDD (mm) | FDD-abs (mm) | MSI (1e-4 s^4/mm^2) | "
      "accel ratio | expr RMSE | jaw RMSE (deg) | disentanglement |";
  std::string rule = "|---|---|---|---|---|---|---|---|---|---|";
  if (timing) {
    s += " train (ms) | predict (frames/s) |";
    rule += "---|---|";
  }
  if (images) {
    s += " ISI | ITF (dB) | identical pairs |";
    rule += "---|---|---|";
  }
  s += "\n" + rule + "\n";
  for (const Row& r : rows) {
    if (r.images_only) {
      // The tracked ground truth: only its own smoothness (and rendered stability) is defined.
      s += fmt::format("| {} | - | - | - | - | {} | 1 | - | - | - |", r.label, FormatMsi(r.metrics.msi));
      if (timing) s += " - | - |";
    } else {
      s += fmt::format("| {} | {:.3f} | {:.3f} | {:.4f} | {:.4f} | {} | {:.3f} | {:.4f} | {:.3f} | {:.3f} |",
                       r.label, r.metrics.mve * 1e3, r.metrics.mean_ve * 1e3, r.metrics.fdd * 1e3,
                       r.metrics.fdd_abs * 1e3, FormatMsi(r.metrics.msi), r.metrics.accel_ratio,
                       r.metrics.expr_rmse, r.metrics.jaw_rmse_deg, r.disentanglement);
      if (timing) {
        s += fmt::format(" {} | {} |", r.train_ms > 0 ? fmt::format("{:.1f}", r.train_ms) : "-",
                         r.predict_fps > 0 ? fmt::format("{:.3g}", r.predict_fps) : "-");
      }
    }
    if (images) {
      s += r.rendered > 0 ? fmt::format(" {:.4f} | {} | {:.1f} % |", r.isi, FormatItf(r),
                                        100 * r.IdenticalShare())
                          : std::string(" - | - | - |");
    }
    s += "\n";
  }
  return s;
}

// Cross-identity (Table-2 style): no ground truth, image metrics of the driven avatar only.
std::string DriveTable(const std::vector<Row>& rows) {
  std::string s =
      "| Method | ISI | ITF (dB) | identical pairs | mean \\|expr\\| | frames | train (ms) | "
      "predict (frames/s) |\n"
      "|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    s += fmt::format("| {} | {:.4f} | {} | {:.1f} % | {:.3f} | {} | {} | {} |\n", r.label, r.isi,
                     FormatItf(r), 100 * r.IdenticalShare(), r.activity, r.rendered,
                     r.train_ms > 0 ? fmt::format("{:.1f}", r.train_ms) : "-",
                     r.predict_fps > 0 ? fmt::format("{:.3g}", r.predict_fps) : "-");
  }
  return s;
}

// Frames per second from a dataset's timestamps (seconds), 30 when they are absent or flat.
double FrameRate(const dataset::PairedDataset& d) {
  const Eigen::Index t = d.timestamp.size();
  if (t >= 2) {
    const double span = d.timestamp(t - 1) - d.timestamp(0);
    if (span > 0 && std::isfinite(span)) return double(t - 1) / span;
  }
  return 30.0;
}

struct Split {
  dataset::PairedDataset train;
  std::vector<dataset::PairedDataset> test;  // one per subject (each has its own shape)
};

// ARKit (T, 51) of a cross-identity driver: a paired dataset's arkit, or a mocap recording.
Result<Eigen::MatrixXd> ReadDriver(const std::string& path) {
  if (path.ends_with(".npz")) {
    SPLATCAST_ASSIGN_OR_RETURN(auto d, dataset::ReadPairedDataset(path));
    return d.arkit;
  }
  SPLATCAST_ASSIGN_OR_RETURN(auto frames, dataset::ReadSequence(path));
  return dataset::WeightsMatrix(frames);
}

template <typename Args>
int RunDrive(const Args& a, const std::vector<MethodSpec>& methods, const flame::FlameModel& model,
             const Eigen::MatrixXd& prior, AvatarRender* ar) {
  auto train = ReadAll(a.train);
  if (!train) return Fail(train.error().ToString());
  if (train->NumExpr() != model.NumExpr())
    return Fail(fmt::format("datasets have {} expression coefficients, the model {}",
                            train->NumExpr(), model.NumExpr()));
  if (prior.cols() != model.NumExpr() + 3)
    return Fail(fmt::format("prior has {} columns, the model needs {}", prior.cols(), model.NumExpr() + 3));
  auto x = ReadDriver(a.drive);
  if (!x) return Fail(x.error().ToString());
  if (x->rows() < 2) return Fail(a.drive + ": fewer than 2 frames");
  const Eigen::MatrixXd xs = x->topRows(std::min<Eigen::Index>(x->rows(), ar->max_frames));
  std::vector<Row> rows;
  core::ProgressBar bar("eval", int64_t(methods.size()), "methods");
  for (const MethodSpec& m : methods) {
    Row row;
    row.label = m.prior_only ? "W_ER (prior only)" : m.options.Label();
    if (!m.prior_only && m.options.method == mapper::Method::kRidgeEr)
      row.label = fmt::format("RR+ER (lambda={:g})", m.options.lambda);
    mapper::Regressor reg;
    if (m.prior_only) {
      reg = mapper::Regressor::FromLinear(prior, Eigen::VectorXd::Zero(prior.cols()));
    } else {
      const auto t0 = Clock::now();
      auto r = mapper::Regressor::Fit(train->arkit, train->Targets(), m.options, prior);
      if (!r) return Fail(row.label + ": " + r.error().ToString());
      row.train_ms = MsSince(t0);
      reg = std::move(*r);
    }
    const auto t0 = Clock::now();
    const Eigen::MatrixXd pred = reg.Predict(xs);
    row.predict_fps = double(xs.rows()) / std::max(MsSince(t0) / 1e3, 1e-9);
    double activity = 0;
    auto st = RenderSequence(*ar, pred, &activity);
    if (!st) return Fail(row.label + ": " + st.error().ToString());
    AddStability(*st, activity, &row);
    rows.push_back(std::move(row));
    bar.Advance();
  }
  bar.Finish();
  const std::string table = DriveTable(rows);
  std::printf("%s\n%s", a.title.c_str(), table.c_str());
  std::printf("driver %s (%lld of %lld frames), avatar %s, models trained on %lld frames; %dx%d, %s\n",
              a.drive.c_str(), static_cast<long long>(xs.rows()), static_cast<long long>(x->rows()),
              a.avatar.c_str(), static_cast<long long>(train->NumFrames()), a.render_size,
              a.render_size, std::string(ar->renderer->Name()).c_str());
  if (!a.markdown.empty()) {
    if (auto s = core::WriteFileText(a.markdown, table); !s) return Fail(s.error().ToString());
  }
  return 0;
}

void RegisterEval(CLI::App& app) {
  struct Args {
    std::string flame, prior, methods = "rr,rr+er,knn,mlp,prior";
    std::vector<std::string> data, train, test;
    double split = 0.9, alpha = 0.1, lambda = 1.0;
    uint64_t seed = 0;
    std::string markdown, report, per_frame, title = "ARKit -> FLAME mapping";
    int epochs = 200;
    std::string avatar, drive;
    int render_frames = 150, render_size = 256;
    float render_radius = 0.7f;
    bool no_timing = false;
  };
  auto a = std::make_shared<Args>();
  auto* sub = app.add_subcommand(
      "eval",
      "Train every method and compare them on a test set (Table-1 style): self-reenactment "
      "(--data, temporal split per subject) or subject generalisation (--train / --test)");
  sub->add_option("--flame", a->flame, "FLAME-format model .npz (the subjects' model)")->required();
  sub->add_option("--prior", a->prior, "W_ER prior .npz")->required();
  sub->add_option("--methods", a->methods, "comma list of rr, rr+er, knn, mlp (the paper's, hidden 32 -> 64), mlpH1-H2... (other "
                  "layers), prior")
      ->capture_default_str();
  sub->add_option("--data", a->data, "self-reenactment: one paired dataset per subject");
  sub->add_option("--split", a->split, "self-reenactment: training share of each sequence")
      ->capture_default_str();
  sub->add_option("--train", a->train, "generalisation: training subjects");
  sub->add_option("--test", a->test, "generalisation: test subjects");
  sub->add_option("--alpha", a->alpha, "ridge strength")->capture_default_str();
  sub->add_option("--lambda", a->lambda, "ER strength")->capture_default_str();
  sub->add_option("--epochs", a->epochs, "MLP maximum epochs")->capture_default_str();
  sub->add_option("--seed", a->seed, "MLP seed")->capture_default_str();
  sub->add_option("--markdown", a->markdown, "write the table as Markdown");
  sub->add_flag("--no-timing", a->no_timing,
                "leave the train / predict time columns out (a table that is the same on every "
                "run, for checks)");
  sub->add_option("--report", a->report, "write an HTML report (table, W heatmaps, error plots)");
  sub->add_option("--per-frame", a->per_frame,
                  "write the per-frame maximum vertex error (mm) of every method as CSV (test "
                  "subjects concatenated; the quantity MVE averages)");
  sub->add_option("--title", a->title, "report / table title");
  sub->add_option("--avatar", a->avatar,
                  "GaussianAvatars avatar bound to the --flame model (e.g. `splatcast synth "
                  "avatar`): render each method's predictions and add ISI / ITF (temporal "
                  "stability of adjacent rendered frames) to the table");
  sub->add_option("--drive", a->drive,
                  "cross-identity: an ARKit sequence of another subject (paired .npz, Live Link "
                  "Face / Face Cap / recording CSV) driving --avatar with models trained on "
                  "--train; no ground truth, so ISI / ITF only (Table-2 style)");
  sub->add_option("--render-frames", a->render_frames,
                  "frames rendered per test sequence for ISI / ITF (the first ones)")
      ->capture_default_str();
  sub->add_option("--render-size", a->render_size, "rendered image side, pixels")
      ->capture_default_str();
  sub->add_option("--render-radius", a->render_radius, "camera distance, metres (fovy 20)")
      ->capture_default_str();
  SetAction(sub, [a] {
    auto methods = ParseMethods(a->methods, a->alpha, a->lambda, a->seed);
    if (!methods) return Fail(methods.error().ToString());
    for (auto& m : *methods) m.options.mlp_max_epochs = a->epochs;
    const bool drive = !a->drive.empty();
    if (drive && (a->avatar.empty() || a->train.empty() || !a->test.empty() || !a->data.empty()))
      return Fail("--drive needs --avatar and --train (the avatar subject's pairs), and no --test / --data");
    const bool self = !a->data.empty();
    if (!drive && self == (!a->train.empty() || !a->test.empty())) {
      return Fail("give either --data (self-reenactment) or --train and --test (generalisation)");
    }
    if (!drive && !self && (a->train.empty() || a->test.empty())) return Fail("--train and --test are both needed");
    if (self && !(a->split > 0 && a->split < 1)) return Fail("--split must be in (0, 1)");
    auto model = flame::LoadFlameModel(a->flame);
    if (!model) return Fail(model.error().ToString());
    auto truth = dataset::ArkitTruthFromModel(*model);
    if (!truth) return Fail(truth.error().ToString());
    auto prior = mapper::ReadPrior(a->prior);
    if (!prior) return Fail(prior.error().ToString());
    std::optional<AvatarRender> ar;
    if (!a->avatar.empty()) {
      auto made = MakeAvatarRender(*model, a->avatar, a->render_size, a->render_radius, a->render_frames);
      if (!made) return Fail(made.error().ToString());
      ar = std::move(*made);
    }
    if (drive) return RunDrive(*a, *methods, *model, *prior, &*ar);
    // Splits: self-reenactment trains one model per subject, so it is a list of splits.
    std::vector<Split> splits;
    if (self) {
      for (const auto& p : a->data) {
        auto d = dataset::ReadPairedDataset(p);
        if (!d) return Fail(d.error().ToString());
        const Eigen::Index cut = Eigen::Index(std::floor(a->split * double(d->NumFrames())));
        if (cut < 1 || cut >= d->NumFrames()) return Fail(p + ": too few frames for --split");
        splits.push_back({d->Slice(0, cut), {d->Slice(cut, d->NumFrames())}});
      }
    } else {
      auto train = ReadAll(a->train);
      if (!train) return Fail(train.error().ToString());
      Split s{*train, {}};
      for (const auto& p : a->test) {
        auto d = dataset::ReadPairedDataset(p);
        if (!d) return Fail(d.error().ToString());
        s.test.push_back(*d);
      }
      splits.push_back(std::move(s));
    }
    for (const Split& s : splits) {
      if (s.train.arkit.rows() == 0) return Fail("empty training set");
      if (s.train.NumExpr() != model->NumExpr()) {
        return Fail(fmt::format("datasets have {} expression coefficients, the model {}",
                                s.train.NumExpr(), model->NumExpr()));
      }
    }
    if (prior->cols() != model->NumExpr() + 3) {
      return Fail(fmt::format("prior has {} columns, the model needs {}", prior->cols(), model->NumExpr() + 3));
    }
    const int nv = int(truth->fields.rows() / 3);
    const std::vector<bool> upper = mapper::UpperFaceFromRegions(truth->regions);
    // One evaluator per test subject (its identity).
    struct SubjectEval {
      std::unique_ptr<mapper::ExpressionJawFitter> fitter;
      std::unique_ptr<mapper::MeshEvaluator> evaluator;
    };
    auto make_eval = [&](const dataset::PairedDataset& d) -> Result<SubjectEval> {
      std::vector<float> shape(d.shape.data(), d.shape.data() + d.shape.size());
      SPLATCAST_ASSIGN_OR_RETURN(auto f, mapper::ExpressionJawFitter::Create(*model, shape, {}));
      SubjectEval se;
      se.fitter = std::make_unique<mapper::ExpressionJawFitter>(std::move(f));
      se.evaluator = std::make_unique<mapper::MeshEvaluator>(*se.fitter, upper, truth->regions, nv);
      return se;
    };
    auto generic = make_eval(dataset::PairedDataset());
    if (!generic) return Fail(generic.error().ToString());

    std::vector<Row> rows;
    int64_t total_test = 0;
    for (const Split& s : splits) {
      for (const auto& t : s.test) total_test += t.NumFrames();
    }
    core::ProgressBar bar("eval", int64_t(methods->size() * splits.size()), "fits");
    for (const MethodSpec& m : *methods) {
      Row row;
      row.label = m.prior_only ? "W_ER (prior only)" : m.options.Label();
      if (!m.prior_only && m.options.method == mapper::Method::kRidgeEr) {
        row.label = fmt::format("RR+ER (lambda={:g})", m.options.lambda);
      }
      row.metrics.per_frame_max.clear();
      double sum_w = 0;
      double dis_sum = 0;
      for (const Split& s : splits) {
        mapper::Regressor reg;
        if (m.prior_only) {
          reg = mapper::Regressor::FromLinear(*prior, Eigen::VectorXd::Zero(prior->cols()));
        } else {
          const auto t0 = Clock::now();
          auto r = mapper::Regressor::Fit(s.train.arkit, s.train.Targets(), m.options, *prior);
          if (!r) return Fail(row.label + ": " + r.error().ToString());
          row.train_ms += MsSince(t0) / double(splits.size());
          reg = std::move(*r);
        }
        if (reg.is_linear() && row.w.size() == 0) row.w = reg.weights();
        for (const auto& t : s.test) {
          auto se = make_eval(t);
          if (!se) return Fail(se.error().ToString());
          const auto t0 = Clock::now();
          Eigen::MatrixXd pred = reg.Predict(t.arkit);
          const double sec = MsSince(t0) / 1e3;
          row.predict_fps += (double(t.NumFrames()) / std::max(sec, 1e-9)) * double(t.NumFrames()) / double(total_test);
          auto met = se->evaluator->Evaluate(pred, t.Targets(), FrameRate(t));
          if (!met) return Fail(met.error().ToString());
          if (ar) {
            double activity = 0;
            auto st = RenderSequence(*ar, pred, &activity);
            if (!st) return Fail(row.label + ": " + st.error().ToString());
            AddStability(*st, activity, &row);
          }
          const double w = double(t.NumFrames());
          row.metrics.mve += w * met->mve;
          row.metrics.mean_ve += w * met->mean_ve;
          row.metrics.fdd += w * met->fdd;
          row.metrics.fdd_abs += w * met->fdd_abs;
          row.metrics.accel_var += w * met->accel_var;
          row.metrics.accel_var_gt += w * met->accel_var_gt;
          row.metrics.accel_ratio += w * met->accel_ratio;
          row.metrics.expr_rmse += w * met->expr_rmse;
          row.metrics.jaw_rmse_deg += w * met->jaw_rmse_deg;
          row.metrics.per_frame_max.insert(row.metrics.per_frame_max.end(), met->per_frame_max.begin(),
                                           met->per_frame_max.end());
          sum_w += w;
        }
        auto dis = generic->evaluator->Disentanglement(reg);
        if (!dis) return Fail(dis.error().ToString());
        dis_sum += *dis;
        bar.Advance();
      }
      row.metrics.mve /= sum_w;
      row.metrics.mean_ve /= sum_w;
      row.metrics.fdd /= sum_w;
      row.metrics.fdd_abs /= sum_w;
      // MSI of the test set: 1 / the frame-weighted mean of the subjects' variances.
      row.metrics.accel_var /= sum_w;
      row.metrics.accel_var_gt /= sum_w;
      row.metrics.msi = mapper::MsiFromVariance(row.metrics.accel_var);
      row.metrics.msi_gt = mapper::MsiFromVariance(row.metrics.accel_var_gt);
      row.metrics.accel_ratio /= sum_w;
      row.metrics.expr_rmse /= sum_w;
      row.metrics.jaw_rmse_deg /= sum_w;
      row.disentanglement = dis_sum / double(splits.size());
      rows.push_back(std::move(row));
    }
    bar.Finish();
    {  // the tracked ground truth: its MSI (and, rendered the same way, its stability) to aim for
      Row gt;
      gt.label = "Ground truth (tracked)";
      gt.images_only = true;
      if (!rows.empty()) gt.metrics.msi = rows.front().metrics.msi_gt;
      for (const Split& s : splits) {
        if (!ar) break;
        for (const auto& t : s.test) {
          double activity = 0;
          auto st = RenderSequence(*ar, t.Targets(), &activity);
          if (!st) return Fail("ground truth: " + st.error().ToString());
          AddStability(*st, activity, &gt);
        }
      }
      rows.push_back(std::move(gt));
    }
    // Reference: the disentanglement of the generic performer's own fields (ideal locality of
    // the regions through this model), i.e. of W_ER's targets.
    const std::string table = MarkdownTable(rows, bool(ar), !a->no_timing);
    std::printf("%s\n%s", a->title.c_str(), table.c_str());
    std::printf("test frames: %lld; %zu training split(s)\n", static_cast<long long>(total_test), splits.size());
    if (ar) {
      std::printf("ISI / ITF: first %d frames of each test sequence, %dx%d, %s\n",
                  ar->max_frames, a->render_size, a->render_size, std::string(ar->renderer->Name()).c_str());
    }
    if (!a->markdown.empty()) {
      if (auto st = core::WriteFileText(a->markdown, table); !st) return Fail(st.error().ToString());
    }
    if (!a->per_frame.empty()) {
      std::string csv = "frame";
      std::vector<const Row*> scored;
      for (const Row& r : rows) {
        if (r.images_only) continue;
        scored.push_back(&r);
        csv += "," + r.label;
      }
      csv += "\n";
      const size_t n = scored.empty() ? 0 : scored.front()->metrics.per_frame_max.size();
      for (size_t t = 0; t < n; ++t) {
        csv += std::to_string(t);
        for (const Row* r : scored) csv += fmt::format(",{:.4f}", r->metrics.per_frame_max[t] * 1e3);
        csv += "\n";
      }
      if (auto st = core::WriteFileText(a->per_frame, csv); !st) return Fail(st.error().ToString());
    }
    if (!a->report.empty()) {
      std::string html = fmt::format(
          "<!doctype html><html><head><meta charset='utf-8'><title>{0}</title><style>body{{font-family:"
          "sans-serif;margin:2em}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:"
          "4px 8px}}figure{{margin:1em 0}}</style></head><body><h1>{0}</h1>",
          a->title);
      html += "<table><tr><th>Method</th><th>MVE (mm)</th><th>mean VE (mm)</th><th>FDD (mm)</th><th>MSI (1e-4 s^4/mm^2)</th>"
              "<th>expr RMSE</th><th>jaw RMSE (deg)</th><th>disentanglement</th><th>train (ms)</th></tr>";
      for (const Row& r : rows) {
        if (r.images_only) continue;
        html += fmt::format("<tr><td>{}</td><td>{:.3f}</td><td>{:.3f}</td><td>{:.4f}</td><td>{}</td><td>{:.4f}</td>"
                            "<td>{:.3f}</td><td>{:.3f}</td><td>{:.1f}</td></tr>",
                            r.label, r.metrics.mve * 1e3, r.metrics.mean_ve * 1e3, r.metrics.fdd * 1e3,
                            FormatMsi(r.metrics.msi), r.metrics.expr_rmse, r.metrics.jaw_rmse_deg,
                            r.disentanglement, r.train_ms);
      }
      html += "</table><p>Metric definitions: docs/metrics.md.</p><h2>Mapping matrices</h2>";
      for (const Row& r : rows) {
        if (r.w.size() > 0) html += Svg(r.w, r.label + " W");
      }
      html += Svg(*prior, "W_ER (fitted to the generic reference meshes)");
      // Ground truth: the least-squares linear map of the test frames themselves (an oracle).
      {
        dataset::PairedDataset all_test;
        std::vector<dataset::PairedDataset> tests;
        for (const Split& s : splits) tests.insert(tests.end(), s.test.begin(), s.test.end());
        auto cat = dataset::Concatenate(tests);
        if (cat) {
          mapper::TrainOptions o;
          o.method = mapper::Method::kRidge;
          o.alpha = 1e-6;
          auto oracle = mapper::Regressor::Fit(cat->arkit, cat->Targets(), o);
          if (oracle) html += Svg(oracle->weights(), "Ground truth: least-squares map of the test frames (oracle)");
        }
      }
      html += "<h2>Per-frame error</h2>" + ErrorPlot(rows, "test frames, subjects concatenated");
      html += "</body></html>\n";
      if (auto st = core::WriteFileText(a->report, html); !st) return Fail(st.error().ToString());
      std::printf("report: %s\n", a->report.c_str());
    }
    return 0;
  });
}

// ---- map -----------------------------------------------------------------------------------

void RegisterMap(CLI::App& app) {
  struct Args {
    std::string model, input, out, head = "global";
    bool no_eyes = false, translation = false, mirror = false;
    int calibrate = 0, offset_vertices = 5143;
  };
  auto a = std::make_shared<Args>();
  auto* sub = app.add_subcommand(
      "map", "Map an ARKit sequence (Live Link Face CSV, Face Cap .txt, recording CSV) to a "
             "GaussianAvatars motion .npz (for --motion_path)");
  sub->add_option("--model", a->model, "trained model .npz")->required();
  sub->add_option("--input", a->input, "ARKit sequence")->required();
  sub->add_option("--out", a->out, "motion .npz to write")->required();
  sub->add_option("--head", a->head, "head rotation goes to: global, neck or none")->capture_default_str();
  sub->add_flag("--no-eyes", a->no_eyes, "leave eyes_pose at zero");
  sub->add_flag("--translation", a->translation, "apply the head translation (off: avatar stays centred)");
  sub->add_flag("--mirror", a->mirror, "the sender reports a mirrored image");
  sub->add_option("--calibrate", a->calibrate,
                  "average the first N frames' pose as the neutral pose (0 = none)")
      ->capture_default_str();
  sub->add_option("--offset-vertices", a->offset_vertices,
                  "vertex count of the zero dynamic_offset (GaussianAvatars: 5143)")
      ->capture_default_str();
  SetAction(sub, [a] {
    auto model = mapper::Regressor::Load(a->model);
    if (!model) return Fail(model.error().ToString());
    auto frames = dataset::ReadSequence(a->input);
    if (!frames) return Fail(frames.error().ToString());
    mapper::HeadEyeOptions o;
    if (a->head == "global") o.head = mapper::HeadEyeOptions::HeadTarget::kGlobal;
    else if (a->head == "neck") o.head = mapper::HeadEyeOptions::HeadTarget::kNeck;
    else if (a->head == "none") o.head = mapper::HeadEyeOptions::HeadTarget::kNone;
    else return Fail("--head must be global, neck or none");
    o.eyes = !a->no_eyes;
    o.translation = a->translation;
    o.mirror = a->mirror;
    auto fm = mapper::FrameMapper::Create(*model, o);
    if (!fm) return Fail(fm.error().ToString());
    if (a->calibrate > 0) {
      arkit::BlendshapeFrame neutral = frames->front();
      const int n = std::min<int>(a->calibrate, int(frames->size()));
      for (int k = 0; k < 3; ++k) {
        double r = 0, t = 0;
        for (int i = 0; i < n; ++i) {
          r += (*frames)[size_t(i)].head_rotation[size_t(k)];
          t += (*frames)[size_t(i)].head_translation[size_t(k)];
        }
        neutral.head_rotation[size_t(k)] = float(r / n);
        neutral.head_translation[size_t(k)] = float(t / n);
      }
      for (int k = 0; k < 2; ++k) {
        double l = 0, r = 0;
        for (int i = 0; i < n; ++i) {
          l += (*frames)[size_t(i)].left_eye[size_t(k)];
          r += (*frames)[size_t(i)].right_eye[size_t(k)];
        }
        neutral.left_eye[size_t(k)] = float(l / n);
        neutral.right_eye[size_t(k)] = float(r / n);
      }
      fm->Calibrate(neutral);
    }
    std::vector<mapper::FlameFrame> out(frames->size());
    std::vector<double> ts(frames->size());
    core::ProgressBar bar("map", int64_t(frames->size()), "frames");
    for (size_t i = 0; i < frames->size(); ++i) {
      fm->Map((*frames)[i], out[i]);
      ts[i] = (*frames)[i].timestamp_s - frames->front().timestamp_s;
      if ((i & 255) == 0) bar.Set(int64_t(i));
    }
    bar.Finish();
    if (auto s = mapper::WriteMotionNpz(a->out, out, ts, a->offset_vertices); !s) return Fail(s.error().ToString());
    std::printf("mapped %zu frames with %s -> %s\n", frames->size(), model->options().Label().c_str(), a->out.c_str());
    return 0;
  });
}

// ---- fit-prior -----------------------------------------------------------------------------

void RegisterFitPrior(CLI::App& app) {
  struct Args {
    std::string model, meshes, out;
  };
  auto a = std::make_shared<Args>();
  auto* sub = app.add_subcommand(
      "fit-prior", "Fit W_ER to reference meshes (neutral + 51 ARKit blendshapes, OBJ): expression "
                   "by least squares and jaw by LM with the shape fixed, minus the neutral fit");
  sub->add_option("--model", a->model, "FLAME-format model .npz / .pkl")->required();
  sub->add_option("--meshes", a->meshes, "folder with neutral.obj and <arkitName>.obj")->required();
  sub->add_option("--out", a->out, "prior .npz to write")->required();
  SetAction(sub, [a] {
    auto model = flame::LoadFlameModel(a->model);
    if (!model) return Fail(model.error().ToString());
    auto meshes = dataset::ReadReferenceMeshes(a->meshes);
    if (!meshes) return Fail(meshes.error().ToString());
    mapper::FitOptions o;
    o.target_vertices = int(meshes->neutral.size() / 3);
    if (o.target_vertices > model->NumVertices()) {
      return Fail(fmt::format("meshes have {} vertices, the model {}", o.target_vertices, model->NumVertices()));
    }
    auto fitter = mapper::ExpressionJawFitter::Create(*model, {}, {}, o);
    if (!fitter) return Fail(fitter.error().ToString());
    auto prior = mapper::FitPrior(*fitter, meshes->neutral, meshes->blendshapes, /*show_progress=*/true);
    if (!prior) return Fail(prior.error().ToString());
    if (auto s = mapper::WritePrior(a->out, *prior); !s) return Fail(s.error().ToString());
    std::printf("W_ER (51 x %lld) -> %s; fit RMS: neutral %.3g mm, blendshapes mean %.3g mm, max %.3g mm\n",
                static_cast<long long>(prior->w_er.cols()), a->out.c_str(), prior->neutral_rms * 1e3,
                prior->rms.mean() * 1e3, prior->rms.maxCoeff() * 1e3);
    return 0;
  });
}

// ---- synth pairs / refmeshes ---------------------------------------------------------------

void RegisterSynthPairs(CLI::App& app) {
  struct Args {
    std::string model, arkit, out;
    uint64_t seed = 1;
    int frames = 1800, fit_vertices = 1500;
    double fps = 30, style = 1.0, expr_noise = 0.03, jaw_noise = 0.004, ridge = 1e-3;
  };
  auto a = std::make_shared<Args>();
  auto* sub = SynthGroup(app)->add_subcommand(
      "pairs", "Synthetic paired dataset of one subject: ARKit input + tracked FLAME ground truth");
  sub->add_option("--model", a->model, "procedural head .npz (`splatcast synth model`)")->required();
  sub->add_option("--seed", a->seed, "subject seed (identity and performance style)")->capture_default_str();
  sub->add_option("--frames", a->frames, "generated frames")->capture_default_str();
  sub->add_option("--fps", a->fps, "frame rate of the generated input")->capture_default_str();
  sub->add_option("--arkit", a->arkit, "use a real ARKit recording as input instead of the generator");
  sub->add_option("--style", a->style, "scale of the subject's personal deviations (0 = generic)")
      ->capture_default_str();
  sub->add_option("--expr-noise", a->expr_noise, "tracking noise on expression")->capture_default_str();
  sub->add_option("--jaw-noise", a->jaw_noise, "tracking noise on the jaw, radians")->capture_default_str();
  sub->add_option("--fit-vertices", a->fit_vertices, "tracker vertex subset size")->capture_default_str();
  sub->add_option("--tracker-ridge", a->ridge, "tracker's relative expression regularisation")
      ->capture_default_str();
  sub->add_option("--out", a->out, "paired dataset .npz to write")->required();
  SetAction(sub, [a] {
    auto model = flame::LoadFlameModel(a->model);
    if (!model) return Fail(model.error().ToString());
    auto truth = dataset::ArkitTruthFromModel(*model);
    if (!truth) return Fail(truth.error().ToString());
    dataset::Frames rec;
    dataset::SyntheticOptions o;
    if (!a->arkit.empty()) {
      auto r = dataset::ReadSequence(a->arkit);
      if (!r) return Fail(r.error().ToString());
      rec = std::move(*r);
      o.recording = &rec;
    }
    o.seed = a->seed;
    o.frames = a->frames;
    o.fps = a->fps;
    o.style = a->style;
    o.expr_noise = a->expr_noise;
    o.jaw_noise = a->jaw_noise;
    o.fit_vertices = a->fit_vertices;
    o.tracker_ridge = a->ridge;
    o.show_progress = true;
    auto d = dataset::GenerateSubject(*model, *truth, o);
    if (!d) return Fail(d.error().ToString());
    if (auto s = dataset::WritePairedDataset(a->out, *d); !s) return Fail(s.error().ToString());
    std::printf("subject %llu: %lld frames -> %s\n", static_cast<unsigned long long>(a->seed),
                static_cast<long long>(d->NumFrames()), a->out.c_str());
    return 0;
  });
}

void RegisterSynthRefmeshes(CLI::App& app) {
  struct Args {
    std::string model, out;
    uint64_t performer = 0;
    double style = 1.0;
  };
  auto a = std::make_shared<Args>();
  auto* sub = SynthGroup(app)->add_subcommand(
      "refmeshes", "Reference meshes of a generic performer: neutral + 51 isolated ARKit "
                   "blendshapes as OBJ files (the input of `splatcast fit-prior`)");
  sub->add_option("--model", a->model, "procedural head .npz (`splatcast synth model`)")->required();
  sub->add_option("--out", a->out, "folder to write")->required();
  sub->add_option("--performer", a->performer,
                  "0: the generic fields that also generate the subjects (a near-oracle prior); "
                  "N > 0: another performer with its own style of every blendshape (seed N), "
                  "independent of the subjects")
      ->capture_default_str();
  sub->add_option("--style", a->style, "with --performer N: scale of that performer's deviations")
      ->capture_default_str();
  SetAction(sub, [a] {
    auto model = flame::LoadFlameModel(a->model);
    if (!model) return Fail(model.error().ToString());
    auto truth = dataset::ArkitTruthFromModel(*model);
    if (!truth) return Fail(truth.error().ToString());
    auto meshes = a->performer == 0
                      ? dataset::GenericReferenceMeshes(*model, *truth)
                      : dataset::PerformerReferenceMeshes(*model, *truth, a->performer, a->style);
    if (!meshes) return Fail(meshes.error().ToString());
    if (auto s = dataset::WriteReferenceMeshes(a->out, *model, *meshes); !s) return Fail(s.error().ToString());
    std::printf("wrote neutral.obj + 51 blendshapes (%zu vertices) to %s\n", meshes->neutral.size() / 3,
                a->out.c_str());
    return 0;
  });
}

void RegisterMapperCommands(CLI::App& app) {
  RegisterTrain(app);
  RegisterEval(app);
  RegisterMap(app);
  RegisterFitPrior(app);
  RegisterSynthPairs(app);
  RegisterSynthRefmeshes(app);
}

const CommandRegistrar kRegistrar("mapper", &RegisterMapperCommands);

}  // namespace
}  // namespace splatcast::cli
