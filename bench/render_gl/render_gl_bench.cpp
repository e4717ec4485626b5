// Both backends on the same scenes: the procedural demo avatar (100k Gaussians, posed through
// FLAME with a moving expression) at 256^2 and 512^2 from a slowly orbiting camera.
//   backend cpu       : CPU binding + CPU tile rasterizer (all cores)
//   backend gl        : CPU binding, world Gaussians uploaded, GL renderer
//   backend gl_bound  : posed vertices uploaded, binding + rendering on the GPU (SetAvatar /
//                       RenderAvatar): what the daemon should use with GL
// The reported time (manual time) is the render call; counters: fps (renders per second),
// render_cpu_ms (CPU time of all threads in the render call),
// frame_ms (FLAME [+ CPU binding] + render), stage times (GPU timestamps for GL), visible, pairs.
// SPLATCAST_GL_PLATFORM (auto | egl-device | egl-surfaceless | osmesa) picks the GL context,
// SPLATCAST_GL_BLEND_TILE (8 | 16) the blend tile size.
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>

#include <benchmark/benchmark.h>

#include <splatcast/avatar/animated_avatar.h>
#include <splatcast/avatar/avatar.h>
#include <splatcast/flame/model.h>
#include <splatcast/render/renderer.h>
#include <splatcast/render_gl/gl_renderer.h>
#include <splatcast/scene/camera.h>
#include <splatcast/synth/avatar.h>
#include <splatcast/synth/head_model.h>

namespace splatcast {
namespace {

using Clock = std::chrono::steady_clock;

// CPU time of every thread of the process (llvmpipe's workers included): what a frame costs on
// an otherwise idle machine, and on a GPU the driver's CPU overhead.
double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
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

// One GL renderer per process: contexts and shader builds are not what is measured.
render_gl::GlRenderer* SharedGl(std::string* error) {
  static std::unique_ptr<render_gl::GlRenderer> gl;
  static std::string err;
  static bool tried = false;
  if (!tried) {
    tried = true;
    const char* platform = std::getenv("SPLATCAST_GL_PLATFORM");
    const char* tile = std::getenv("SPLATCAST_GL_BLEND_TILE");
    auto r = render_gl::GlRenderer::Create({.platform = platform ? platform : "auto",
                                            .stay_current = true,  // one thread owns it
                                            .blend_tile = tile ? std::atoi(tile) : 8});
    if (r) gl = std::move(*r); else err = r.error().ToString();
  }
  *error = err;
  return gl.get();
}

enum Backend { kCpu = 0, kGl = 1, kGlBound = 2 };
const char* kBackendNames[] = {"cpu", "gl", "gl_bound"};

// Args: backend, image side, Gaussian count.
void BM_DemoAvatar(benchmark::State& state) {
  const auto backend = Backend(state.range(0));
  const int side = int(state.range(1));
  auto anim = DemoAvatar(int(state.range(2)));
  if (!anim) {
    state.SkipWithError("demo avatar generation failed");
    return;
  }
  scene::ThreadPool pool(0);
  std::unique_ptr<render::Renderer> cpu;
  render_gl::GlRenderer* gl = nullptr;
  render::Renderer* renderer = nullptr;
  if (backend == kCpu) {
    cpu = render::CreateCpuRenderer({.pool = &pool});
    renderer = cpu.get();
  } else {
    std::string error;
    gl = SharedGl(&error);
    if (!gl) {
      state.SkipWithError(("no GL context: " + error).c_str());
      return;
    }
    renderer = gl;
    if (backend == kGlBound) {
      const auto& f = anim->model().faces;
      if (!gl->SetAvatar(anim->avatar(), std::span<const int32_t>(f.data(), size_t(f.size())),
                         anim->model().NumVertices())) {
        state.SkipWithError("SetAvatar failed");
        return;
      }
    }
  }
  core::Image image(side, side, 3);
  std::vector<float> expr(size_t(anim->model().NumExpr()), 0.0f);
  std::vector<float> pose(15, 0.0f);
  const std::vector<float> translation(3, 0.0f);
  {  // Warm-up frame: buffer growth and first-use shader compilation are not measured.
    scene::OrbitCamera orbit;
    orbit.width = orbit.height = side;
    orbit.radius = 0.7f;
    if (!anim->SetFrame(expr, pose, translation, &pool) ||
        !(backend == kGlBound ? gl->RenderAvatar(anim->vertices(), orbit.ToCamera(), {}, {.image = &image})
                              : renderer->Render(anim->cloud(), orbit.ToCamera(), {}, {.image = &image}))) {
      state.SkipWithError("warm-up frame failed");
      return;
    }
  }
  double render_ms = 0, frame_ms = 0, cpu_ms = 0, pre = 0, sort = 0, blend = 0, visible = 0,
         pairs = 0;
  int64_t frames = 0;
  for (auto _ : state) {
    const int i = int(frames);
    expr[0] = 0.8f * std::sin(0.1f * float(i));
    pose[6] = 0.15f + 0.1f * std::sin(0.07f * float(i));
    scene::OrbitCamera orbit;
    orbit.width = orbit.height = side;
    orbit.radius = 0.7f;  // the head fills most of the frame at fovy 20
    orbit.yaw_degrees = 20.0f * std::sin(0.05f * float(i));
    const scene::Camera cam = orbit.ToCamera();
    const auto t0 = Clock::now();
    // The bound GL path needs the posed vertices only (PoseMesh); the others bind on the CPU.
    const Status posed = backend == kGlBound ? anim->PoseMesh(expr, pose, translation)
                                             : anim->SetFrame(expr, pose, translation, &pool);
    if (!posed) {
      state.SkipWithError("pose failed");
      break;
    }
    const auto t1 = Clock::now();
    const double c1 = ProcessCpuMs();
    const Status st = backend == kGlBound
                          ? gl->RenderAvatar(anim->vertices(), cam, {}, {.image = &image})
                          : renderer->Render(anim->cloud(), cam, {}, {.image = &image});
    const auto t2 = Clock::now();
    cpu_ms += ProcessCpuMs() - c1;
    if (!st) {
      state.SkipWithError(st.error().ToString().c_str());
      break;
    }
    const double r = std::chrono::duration<double>(t2 - t1).count();
    state.SetIterationTime(r);
    render_ms += r * 1e3;
    frame_ms += std::chrono::duration<double, std::milli>(t2 - t0).count();
    const auto& s = renderer->LastStats();
    pre += s.preprocess_ms;
    sort += s.sort_ms;
    blend += s.blend_ms;
    visible += double(s.visible);
    pairs += double(s.pairs);
    ++frames;
  }
  const double f = double(std::max<int64_t>(frames, 1));
  state.counters["fps"] = 1000.0 * f / std::max(render_ms, 1e-9);
  state.counters["render_ms"] = render_ms / f;
  state.counters["frame_ms"] = frame_ms / f;
  state.counters["render_cpu_ms"] = cpu_ms / f;
  state.counters["preprocess_ms"] = pre / f;
  state.counters["sort_ms"] = sort / f;
  state.counters["blend_ms"] = blend / f;
  state.counters["visible"] = visible / f;
  state.counters["pairs"] = pairs / f;
  state.SetLabel(std::string(kBackendNames[backend]) + ": " + std::string(renderer->Name()));
}
BENCHMARK(BM_DemoAvatar)
    ->ArgNames({"backend", "side", "gaussians"})
    ->ArgsProduct({{kCpu, kGl, kGlBound}, {256, 512}, {100000}})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime();

}  // namespace
}  // namespace splatcast

BENCHMARK_MAIN();
