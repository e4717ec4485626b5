// Mapper speed: one frame through RR+ER (the server's per-frame call), batch mapping, training
// RR+ER on 10,000 frames, and KNN / MLP predict rates. Counters: frames/s.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>

#include <splatcast/mapper/frame_mapper.h>
#include <splatcast/mapper/regressor.h>

namespace splatcast::mapper {
namespace {

struct Data {
  Eigen::MatrixXd x, y, w_er;
};

const Data& GetData(int t) {
  static std::map<int, Data> cache;
  auto it = cache.find(t);
  if (it != cache.end()) return it->second;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> n(0, 1);
  Data d;
  d.x.resize(t, 51);
  for (Eigen::Index i = 0; i < d.x.size(); ++i) d.x.data()[i] = u(rng) * u(rng);
  Eigen::MatrixXd w(51, 103);
  for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = n(rng);
  d.w_er = w * 0.9;
  d.y = d.x * w;
  for (Eigen::Index i = 0; i < d.y.size(); ++i) d.y.data()[i] += 0.01 * n(rng);
  return cache.emplace(t, std::move(d)).first->second;
}

Regressor Train(Method m, int t) {
  const Data& d = GetData(t);
  TrainOptions o;
  o.method = m;
  o.mlp_max_epochs = 3;
  auto r = Regressor::Fit(d.x, d.y, o, d.w_er);
  if (!r) {
    std::fprintf(stderr, "training failed: %s\n", r.error().ToString().c_str());
    std::abort();
  }
  return std::move(r).value();
}

std::vector<arkit::BlendshapeFrame> Frames(int n) {
  const Data& d = GetData(1000);
  std::vector<arkit::BlendshapeFrame> frames(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 51; ++j) frames[i].weights[j] = float(d.x(i % 1000, j));
  }
  return frames;
}

void BM_MapFrameRrEr(benchmark::State& state) {
  auto fm = std::move(FrameMapper::Create(Train(Method::kRidgeEr, 1000),
                                          {.head = HeadEyeOptions::HeadTarget::kNone,
                                           .eyes = false}))
                .value();
  auto frames = Frames(64);
  FlameFrame out;
  size_t i = 0;
  for (auto _ : state) {
    fm.Map(frames[i++ & 63], out);
    benchmark::DoNotOptimize(out);
  }
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()),
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MapFrameRrEr);

void BM_MapFrameRrErWithHeadEyes(benchmark::State& state) {
  auto fm = std::move(FrameMapper::Create(Train(Method::kRidgeEr, 1000))).value();
  auto frames = Frames(64);
  for (auto& f : frames) {
    f.has_head_rotation = f.has_eyes = true;
    f.head_rotation = {0.1f, 0.2f, -0.05f};
    f.left_eye = f.right_eye = {0.05f, -0.1f};
  }
  fm.Calibrate(frames[0]);
  FlameFrame out;
  size_t i = 0;
  for (auto _ : state) {
    fm.Map(frames[i++ & 63], out);
    benchmark::DoNotOptimize(out);
  }
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()),
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MapFrameRrErWithHeadEyes);

void BM_LinearKernel(benchmark::State& state) {
  Regressor r = Train(Method::kRidgeEr, 1000);
  auto k = std::make_unique<LinearKernel>();
  k->Set(r.weights(), r.bias());
  std::vector<float> x(51 * 64);
  for (size_t i = 0; i < x.size(); ++i) x[i] = float(GetData(1000).x.data()[i]);
  alignas(64) float y[kLinearPadded];
  size_t i = 0;
  for (auto _ : state) {
    k->Apply(x.data() + 51 * (i++ & 63), y);
    benchmark::DoNotOptimize(y);
  }
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()),
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_LinearKernel);

void BM_BatchMapRrEr(benchmark::State& state) {
  const int n = int(state.range(0));
  Regressor r = Train(Method::kRidgeEr, 1000);
  auto k = std::make_unique<LinearKernel>();
  k->Set(r.weights(), r.bias());
  std::vector<float> x(size_t(51) * n);
  for (size_t i = 0; i < x.size(); ++i) x[i] = float(GetData(1000).x.data()[i % 51000]);
  std::vector<float> y(size_t(kLinearPadded) * n);
  for (auto _ : state) {
    k->ApplyBatch(x.data(), n, y.data());
    benchmark::DoNotOptimize(y.data());
  }
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()) * n,
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BatchMapRrEr)->Arg(4030);

void BM_BatchPredictEigen(benchmark::State& state) {
  Regressor r = Train(Method::kRidgeEr, 1000);
  const Data& d = GetData(10000);
  for (auto _ : state) benchmark::DoNotOptimize(r.Predict(d.x));
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()) * 10000,
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BatchPredictEigen)->Unit(benchmark::kMillisecond);

void BM_TrainRrEr10k(benchmark::State& state) {
  const Data& d = GetData(10000);
  TrainOptions o;
  o.method = Method::kRidgeEr;
  for (auto _ : state) benchmark::DoNotOptimize(Regressor::Fit(d.x, d.y, o, d.w_er));
  state.SetLabel("10,000 frames, 51 -> 103");
}
BENCHMARK(BM_TrainRrEr10k)->Unit(benchmark::kMillisecond);

void BM_PredictOne(benchmark::State& state, Method m) {
  Regressor r = Train(m, m == Method::kKnn ? int(state.range(0)) : 2000);
  const Data& d = GetData(1000);
  Eigen::Matrix<float, Eigen::Dynamic, 51, Eigen::RowMajor> x = d.x.cast<float>();
  float y[128];
  size_t i = 0;
  for (auto _ : state) {
    r.PredictOne(x.data() + 51 * (i++ % 1000), y);
    benchmark::DoNotOptimize(y);
  }
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()),
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_PredictOne, Knn, Method::kKnn)->Arg(2700)->Arg(10000);
// The paper's MLP (TrainOptions' default: hidden 32 -> 64, ReLU).
BENCHMARK_CAPTURE(BM_PredictOne, Mlp32x64, Method::kMlp)->Arg(0);

}  // namespace
}  // namespace splatcast::mapper

BENCHMARK_MAIN();
