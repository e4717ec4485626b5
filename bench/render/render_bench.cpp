// Renderer benchmarks on the procedural demo avatar (synth), posed through FLAME + binding.
// Figures: full frame time (FLAME + binding + preprocess + sort + blend) per image size, per-stage
// times (counters *_ms), Gaussian-pixel evaluations per second, scaling with the Gaussian count,
// and the random head-shell scene of docs/reference/3dgs-rasterizer.md B.3 for comparison.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include <splatcast/avatar/animated_avatar.h>
#include <splatcast/avatar/avatar.h>
#include <splatcast/flame/model.h>
#include <splatcast/render/renderer.h>
#include <splatcast/scene/camera.h>
#include <splatcast/synth/avatar.h>
#include <splatcast/synth/head_model.h>

#include "head_scene.h"

namespace splatcast {
namespace {

struct Totals {
  render::RenderStats r;
  double flame_ms = 0, binding_ms = 0, frame_ms = 0;
  double cpu_ms = 0;  // CPU time of all threads: what the frame costs on an otherwise idle machine
  int64_t frames = 0;
  std::vector<double> frame_times;  // wall time of every frame, for the median and quantiles
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = size_t(q * double(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + ptrdiff_t(k), v.end());
  return v[k];
}

double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

void Report(benchmark::State& state, const Totals& t) {
  const double f = double(std::max<int64_t>(1, t.frames));
  state.counters["frame_ms"] = t.frame_ms / f;
  // Per-frame wall-time quantiles: the median is the figure; on a shared machine the
  // 10 % quantile is closer to what an idle one gives.
  state.counters["frame_p50_ms"] = Quantile(t.frame_times, 0.5);
  state.counters["frame_p10_ms"] = Quantile(t.frame_times, 0.1);
  state.counters["cpu_ms_all_threads"] = t.cpu_ms / f;
  state.counters["flame_ms"] = t.flame_ms / f;
  state.counters["binding_ms"] = t.binding_ms / f;
  state.counters["preprocess_ms"] = t.r.preprocess_ms / f;
  state.counters["sort_ms"] = t.r.sort_ms / f;
  state.counters["blend_ms"] = t.r.blend_ms / f;
  state.counters["visible"] = double(t.r.visible) / f;
  state.counters["pairs"] = double(t.r.pairs) / f;
  state.counters["evals"] = double(t.r.evaluations) / f;
  state.counters["evals_per_s"] =
      benchmark::Counter(double(t.r.evaluations), benchmark::Counter::kIsRate);
}

void Add(Totals* t, const render::RenderStats& s) {
  t->r.preprocess_ms += s.preprocess_ms;
  t->r.sort_ms += s.sort_ms;
  t->r.blend_ms += s.blend_ms;
  t->r.total_ms += s.total_ms;
  t->r.visible += s.visible;
  t->r.pairs += s.pairs;
  t->r.evaluations += s.evaluations;
  ++t->frames;
}

std::shared_ptr<flame::FlameModel> DemoModel() {
  static std::shared_ptr<flame::FlameModel> model = [] {
    const synth::HeadModel head = synth::GenerateHeadModel({.seed = 0});
    auto m = flame::FlameModelFromArrays(synth::HeadModelToArrays(head));
    return m ? std::make_shared<flame::FlameModel>(std::move(*m)) : nullptr;
  }();
  return model;
}

std::unique_ptr<avatar::AnimatedAvatar> DemoAvatar(int gaussians) {
  auto model = DemoModel();
  if (!model) return nullptr;
  auto demo = synth::GenerateAvatar(*model, {.num_gaussians = gaussians, .seed = 0});
  if (!demo) return nullptr;
  auto av = avatar::Avatar::FromGaussianPly(demo->gaussians, model->NumFaces(), "demo");
  if (!av) return nullptr;
  auto anim = avatar::AnimatedAvatar::Create(std::move(*av), model);
  return anim ? std::move(*anim) : nullptr;
}

// Args: image side, Gaussian count, threads (0 = all cores), SIMD path (0 = best, 1 = AVX2,
// 2 = scalar: the figures for machines without AVX-512).
void BM_DemoAvatarFrame(benchmark::State& state) {
  const int side = int(state.range(0));
  auto anim = DemoAvatar(int(state.range(1)));
  if (!anim) {
    state.SkipWithError("demo avatar generation failed");
    return;
  }
  scene::ThreadPool pool(int(state.range(2)));
  const render::CpuSimd simd = state.range(3) == 1   ? render::CpuSimd::kAvx2
                               : state.range(3) == 2 ? render::CpuSimd::kScalar
                                                     : render::CpuSimd::kBest;
  auto renderer = render::CreateCpuRenderer({.pool = &pool, .simd = simd});
  scene::OrbitCamera orbit;
  orbit.width = orbit.height = side;
  orbit.radius = 0.7f;  // the head fills most of the frame at fovy 20
  const scene::Camera cam = orbit.ToCamera();
  core::Image image(side, side, 3);
  std::vector<float> expr(size_t(anim->model().NumExpr()), 0.0f);
  std::vector<float> pose(15, 0.0f);
  const std::vector<float> translation(3, 0.0f);
  Totals t;
  int i = 0;
  for (auto _ : state) {
    // A moving expression so that every frame re-poses the mesh.
    expr[0] = 0.8f * std::sin(0.1f * float(i));
    pose[6] = 0.15f + 0.1f * std::sin(0.07f * float(i));
    ++i;
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = ProcessCpuMs();
    if (!anim->SetFrame(expr, pose, translation, &pool).has_value() ||
        !renderer->Render(anim->cloud(), cam, {}, {.image = &image}).has_value()) {
      state.SkipWithError("frame failed");
      break;
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    t.frame_ms += ms;
    t.frame_times.push_back(ms);
    t.cpu_ms += ProcessCpuMs() - c0;
    t.flame_ms += anim->last_flame_ms();
    t.binding_ms += anim->last_binding_ms();
    Add(&t, renderer->LastStats());
  }
  Report(state, t);
  state.SetLabel(std::string(renderer->Name()) + " demo avatar");
}
BENCHMARK(BM_DemoAvatarFrame)
    ->ArgNames({"side", "gaussians", "threads", "simd"})
    ->Args({256, 100000, 0, 0})
    ->Args({512, 100000, 0, 0})
    ->Args({1024, 100000, 0, 0})
    ->Args({512, 25000, 0, 0})
    ->Args({512, 400000, 0, 0})
    ->Args({512, 100000, 1, 0})
    ->Args({512, 100000, 0, 1})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime();

// The probe scene of the reference note (B.3), render only.
void BM_RenderHeadShell(benchmark::State& state) {
  const int side = int(state.range(0));
  const auto cloud = bench::HeadShellScene(int(state.range(1)));
  scene::OrbitCamera orbit;
  orbit.width = orbit.height = side;
  const scene::Camera cam = orbit.ToCamera();
  auto renderer = render::CreateCpuRenderer({.threads = int(state.range(2))});
  core::Image image(side, side, 3);
  Totals t;
  for (auto _ : state) {
    const double c0 = ProcessCpuMs();
    if (!renderer->Render(cloud, cam, {}, {.image = &image}).has_value()) {
      state.SkipWithError("render failed");
      break;
    }
    t.frame_ms += renderer->LastStats().total_ms;
    t.frame_times.push_back(renderer->LastStats().total_ms);
    t.cpu_ms += ProcessCpuMs() - c0;
    Add(&t, renderer->LastStats());
  }
  Report(state, t);
  state.SetLabel(std::string(renderer->Name()) + " random head shell");
}
BENCHMARK(BM_RenderHeadShell)
    ->ArgNames({"side", "gaussians", "threads"})
    ->Args({512, 100000, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace splatcast

BENCHMARK_MAIN();
