// `splatcast render`: an avatar driven by a FLAME sequence (or ARKit recording + mapper) to an
// mp4 or a PNG folder. `splatcast export-ply`: the posed Gaussians of one frame as a standard
// INRIA 3DGS .ply plus the camera as JSON, so any 3DGS viewer shows what splatcast renders.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include <splatcast/avatar/animated_avatar.h>
#include <splatcast/avatar/avatar.h>
#include <splatcast/core/file.h>
#include <splatcast/core/progress.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/flame/model.h>
#include <splatcast/formats/ply.h>
#include <splatcast/image/png.h>
#include <splatcast/mapper/frame_mapper.h>
#include <splatcast/mapper/regressor.h>
#include <splatcast/render/renderer.h>
#include <splatcast/render_gl/gl_renderer.h>
#include <splatcast/scene/camera.h>
#include <splatcast/synth/expression_preview.h>
#include <splatcast/synth/head_model.h>
#include <splatcast/video/mp4_writer.h>

#include "command.h"

namespace splatcast::cli {
namespace {

namespace fs = std::filesystem;

struct SceneArgs {
  std::string avatar;
  std::string model;
  std::string motion;
  std::string arkit;
  std::string mapper;
  int width = 512, height = 512;
  float yaw = 0, pitch = 0, radius = 1.0f, fovy = 20.0f;
  std::vector<float> target = {0, 0, 0};
  std::vector<float> background = {1, 1, 1};
  int threads = 0;
  std::string renderer = "auto";  // auto | gl | cpu
};

void AddSceneOptions(CLI::App* sub, SceneArgs& a) {
  sub->add_option("--avatar", a.avatar,
                  "avatar folder (point_cloud.ply + flame_param.npz) or a 3DGS .ply")
      ->required();
  sub->add_option("--model", a.model, "FLAME model .npz/.pkl (needed for bound avatars)");
  sub->add_option("--motion", a.motion,
                  "FLAME sequence .npz (expr, jaw_pose, rotation, neck_pose, eyes_pose, "
                  "translation); default: the avatar's own flame_param.npz");
  sub->add_option("--arkit", a.arkit, "ARKit recording (Live Link Face CSV, Face Cap, splatcast)");
  sub->add_option("--mapper", a.mapper,
                  "ARKit->FLAME regressor .npz (with --arkit); without it, a procedural --model "
                  "maps the 51 weights through its ground-truth ARKit fields");
  sub->add_option("--width", a.width, "image width")->capture_default_str();
  sub->add_option("--height", a.height, "image height")->capture_default_str();
  sub->add_option("--yaw", a.yaw, "orbit yaw, degrees (0 = facing the avatar)")->capture_default_str();
  sub->add_option("--pitch", a.pitch, "orbit pitch, degrees (camera above > 0)")->capture_default_str();
  sub->add_option("--radius", a.radius, "orbit radius, metres")->capture_default_str();
  sub->add_option("--fovy", a.fovy, "vertical field of view, degrees")->capture_default_str();
  sub->add_option("--target", a.target, "orbit target x y z, metres")->expected(3);
  sub->add_option("--background", a.background, "background r g b in [0,1] (default white)")
      ->expected(3);
  sub->add_option("--threads", a.threads, "render threads (0 = all cores)")->capture_default_str();
}

// Everything one frame needs: the avatar (animated or static), where its frames come from, the
// camera and the renderer.
struct Session {
  SceneArgs args;
  std::unique_ptr<avatar::AnimatedAvatar> animated;
  std::unique_ptr<avatar::Avatar> still;
  avatar::FlameSequence sequence;
  dataset::Frames arkit_frames;
  std::unique_ptr<mapper::FrameMapper> frame_mapper;
  // Direct ARKit mapping through the procedural model's ground truth: expr = E w, jaw = J w.
  Eigen::MatrixXf direct_expr;                    // NumExpr x 51
  Eigen::Matrix<float, Eigen::Dynamic, 3> direct_jaw;  // 51 x 3
  bool direct = false;
  std::unique_ptr<scene::ThreadPool> pool;
  std::unique_ptr<render::Renderer> renderer;
  render_gl::GlRenderer* gl = nullptr;  // set when the GL backend renders
  render::RenderOptions options;

  int Frames() const {
    if (!animated) return 1;
    return (frame_mapper || direct) ? int(arkit_frames.size()) : sequence.frames;
  }
  const scene::GaussianCloud& Cloud() const { return animated ? animated->cloud() : still->cloud(); }

  // A bound avatar on GL is bound on the GPU from the posed vertices; everything else uploads
  // the world-space Gaussians.
  Status Render(const scene::Camera& camera, core::Image* image) {
    if (gl && animated) return gl->RenderAvatar(animated->vertices(), camera, options, {.image = image});
    return renderer->Render(Cloud(), camera, options, {.image = image});
  }

  scene::Camera Camera(float extra_yaw = 0) const {
    scene::OrbitCamera o;
    o.yaw_degrees = args.yaw + extra_yaw;
    o.pitch_degrees = args.pitch;
    o.radius = args.radius;
    o.fovy_degrees = args.fovy;
    o.width = args.width;
    o.height = args.height;
    o.target = Eigen::Vector3f(args.target[0], args.target[1], args.target[2]);
    return o.ToCamera();
  }

  // FLAME, then the binding on the CPU, or only FLAME when GL binds on the GPU.
  Status Apply(std::span<const float> expr, std::span<const float> pose,
               std::span<const float> translation) {
    if (gl) return animated->PoseMesh(expr, pose, translation);
    return animated->SetFrame(expr, pose, translation, pool.get());
  }

  Status Pose(int t) {
    if (!animated) return Ok();
    if (direct) {
      const arkit::BlendshapeFrame& in = arkit_frames[size_t(t)];
      Eigen::VectorXf w(arkit::kNumMapped);
      for (int k = 0; k < arkit::kNumMapped; ++k) w[k] = in.weights[size_t(k)];
      const Eigen::VectorXf expr = direct_expr * w;
      const Eigen::Vector3f jaw = direct_jaw.transpose() * w;
      std::array<float, 15> pose{};
      if (in.has_head_rotation) {  // R = Rx(pitch) Ry(yaw) Rz(roll), as the mapper
        const Eigen::Matrix3f r =
            (Eigen::AngleAxisf(in.head_rotation[0], Eigen::Vector3f::UnitX()) *
             Eigen::AngleAxisf(in.head_rotation[1], Eigen::Vector3f::UnitY()) *
             Eigen::AngleAxisf(in.head_rotation[2], Eigen::Vector3f::UnitZ()))
                .toRotationMatrix();
        const Eigen::AngleAxisf aa(r);
        for (int k = 0; k < 3; ++k) pose[size_t(k)] = aa.angle() * aa.axis()[k];
      }
      for (int k = 0; k < 3; ++k) pose[size_t(6 + k)] = jaw[k];
      const std::array<float, 3> translation{};
      return Apply(std::span<const float>(expr.data(), size_t(expr.size())), pose, translation);
    }
    if (frame_mapper) {
      mapper::FlameFrame f;
      frame_mapper->Map(arkit_frames[size_t(t)], f);
      const auto pose = f.FullPose();
      return Apply(f.Expr(), pose, f.translation);
    }
    return Apply(sequence.Expr(t), sequence.Pose(t), sequence.Translation(t));
  }
};

Result<std::unique_ptr<Session>> OpenSession(const SceneArgs& args) {
  auto s = std::make_unique<Session>();
  s->args = args;
  SPLATCAST_RETURN_IF_ERROR(render::ValidateImageSize(args.width, args.height));
  if (!(args.radius > 0) || !(args.fovy > 0 && args.fovy < 180))
    return Unexpected(ErrorCode::kInvalidArgument, "--radius must be > 0 and --fovy in (0, 180)");
  s->pool = std::make_unique<scene::ThreadPool>(args.threads);
  SPLATCAST_ASSIGN_OR_RETURN(render_gl::Backend backend,
                             render_gl::CreateRenderer(args.renderer, {.pool = s->pool.get()}));
  if (!backend.fallback_reason.empty())
    std::fprintf(stderr, "--renderer auto: using the CPU renderer: %s\n", backend.fallback_reason.c_str());
  s->renderer = std::move(backend.renderer);
  s->gl = backend.gl;
  s->options.background = Eigen::Vector3f(args.background[0], args.background[1], args.background[2]);

  std::shared_ptr<flame::FlameModel> model;
  int faces = avatar::kGaussianAvatarsFaceCount;
  if (!args.model.empty()) {
    SPLATCAST_ASSIGN_OR_RETURN(flame::FlameModel m, flame::LoadFlameModel(args.model));
    model = std::make_shared<flame::FlameModel>(std::move(m));
    faces = model->NumFaces();
  }
  SPLATCAST_ASSIGN_OR_RETURN(avatar::Avatar av, avatar::Avatar::Load(args.avatar, faces));
  if (!av.bound()) {
    s->still = std::make_unique<avatar::Avatar>(std::move(av));
    return s;
  }
  if (!model)
    return Unexpected(ErrorCode::kInvalidArgument,
                      args.avatar + " is bound to a FLAME mesh: pass --model <flame.npz>");
  if (!args.arkit.empty()) {
    SPLATCAST_ASSIGN_OR_RETURN(s->arkit_frames, dataset::ReadSequence(args.arkit));
    if (s->arkit_frames.empty())
      return Unexpected(ErrorCode::kInvalidArgument, args.arkit + ": no frames");
    if (!args.mapper.empty()) {
      SPLATCAST_ASSIGN_OR_RETURN(mapper::Regressor reg, mapper::Regressor::Load(args.mapper));
      SPLATCAST_ASSIGN_OR_RETURN(mapper::FrameMapper fm, mapper::FrameMapper::Create(std::move(reg)));
      s->frame_mapper = std::make_unique<mapper::FrameMapper>(std::move(fm));
    } else {
      auto truth = synth::ArkitGroundTruthFromExtras(*model);
      if (!truth)
        return Unexpected(ErrorCode::kInvalidArgument,
                          "--arkit needs --mapper <regressor.npz>, or a procedural --model with "
                          "ground-truth ARKit fields (" + truth.error().message + ")");
      s->direct_expr.resize(model->NumExpr(), arkit::kNumMapped);
      for (int k = 0; k < arkit::kNumMapped; ++k)
        s->direct_expr.col(k) = synth::FitExpression(*model, truth->fields.col(k));
      s->direct_jaw = truth->jaw;
      s->direct = true;
    }
  } else if (!args.motion.empty()) {
    SPLATCAST_ASSIGN_OR_RETURN(s->sequence, avatar::LoadFlameSequence(args.motion));
  } else {
    s->sequence = av.flame_param();
  }
  SPLATCAST_ASSIGN_OR_RETURN(s->animated, avatar::AnimatedAvatar::Create(std::move(av), model));
  if (s->gl) {
    const auto& f = model->faces;
    SPLATCAST_RETURN_IF_ERROR(s->gl->SetAvatar(
        s->animated->avatar(), std::span<const int32_t>(f.data(), size_t(f.size())), model->NumVertices()));
  }
  return s;
}

bool IsVideoPath(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".mp4" || ext == ".mkv" || ext == ".mov";
}

struct RenderArgs {
  SceneArgs scene;
  std::string out;
  int fps = 0;
  int start = 0;
  int frames = -1;
  int step = 1;
  float turntable = 0;
  int crf = 20;
};

int RunRender(const RenderArgs& ra) {
  auto session = OpenSession(ra.scene);
  if (!session) return Fail(session.error().ToString());
  Session& s = **session;
  const int available = s.Frames();
  const int step = std::max(1, ra.step);
  if (ra.start < 0 || ra.start >= available)
    return Fail(fmt::format("--start {} outside [0, {})", ra.start, available));
  int count = (available - ra.start + step - 1) / step;
  if (!s.animated) count = ra.frames > 0 ? ra.frames : (ra.turntable != 0 ? 120 : 1);
  if (ra.frames > 0) count = std::min(count, ra.frames);
  int fps = ra.fps;
  if (fps <= 0 && (s.frame_mapper || s.direct) && s.arkit_frames.size() > 1) {
    const double span = s.arkit_frames.back().timestamp_s - s.arkit_frames.front().timestamp_s;
    if (span > 0) fps = int(std::lround((double(s.arkit_frames.size()) - 1) / span / step));
  }
  if (fps <= 0 || fps > 240) fps = 30;

  const bool video = IsVideoPath(ra.out);
  std::unique_ptr<video::VideoWriter> writer;
  if (video) {
    auto w = video::VideoWriter::Open(ra.out, ra.scene.width, ra.scene.height,
                                      {.fps = fps, .crf = ra.crf, .preset = "medium"});
    if (!w) return Fail(w.error().ToString());
    writer = std::move(*w);
  } else {
    std::error_code ec;
    fs::create_directories(ra.out, ec);
    if (ec) return Fail("cannot create folder " + ra.out + ": " + ec.message());
  }

  core::Image image(ra.scene.width, ra.scene.height, 3);
  double render_ms = 0, pose_ms = 0;
  core::ProgressBar bar("render", count, "frames");
  for (int i = 0; i < count; ++i) {
    const int t = s.animated ? ra.start + i * step : 0;
    const auto t0 = std::chrono::steady_clock::now();
    if (auto st = s.Pose(t); !st) return Fail(st.error().ToString());
    const auto t1 = std::chrono::steady_clock::now();
    const float yaw = count > 1 ? ra.turntable * float(i) / float(count) : 0.0f;
    if (auto st = s.Render(s.Camera(yaw), &image); !st)
      return Fail(st.error().ToString());
    pose_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    render_ms += s.renderer->LastStats().total_ms;
    if (writer) {
      if (auto st = writer->Write(image); !st) return Fail(st.error().ToString());
    } else {
      const auto path = fs::path(ra.out) / fmt::format("frame_{:05d}.png", i);
      if (auto st = image::WritePng(path.string(), image); !st) return Fail(st.error().ToString());
    }
    bar.Advance();
  }
  if (writer) {
    if (auto st = writer->Close(); !st) return Fail(st.error().ToString());
  }
  const double rate = bar.Rate();
  bar.Finish();
  std::printf("rendered %d frames %dx%d to %s: %.1f frames/s overall; per frame %.2f ms FLAME + "
              "binding, %.2f ms render (%s)\n",
              count, ra.scene.width, ra.scene.height, ra.out.c_str(), rate, pose_ms / count,
              render_ms / count, std::string(s.renderer->Name()).c_str());
  return 0;
}

struct ExportArgs {
  SceneArgs scene;
  std::string out;
  std::string camera_json;
  int frame = 0;
};

std::string CameraJson(const scene::Camera& c) {
  const Eigen::Matrix3f c2w = c.rotation.transpose();
  const Eigen::Vector3f pos = c.Position();
  auto row = [](const Eigen::RowVector3f& r) { return fmt::format("[{}, {}, {}]", r[0], r[1], r[2]); };
  std::string w2c;
  for (int i = 0; i < 4; ++i) {
    Eigen::RowVector4f r = Eigen::RowVector4f::Zero();
    if (i < 3) {
      r.head<3>() = c.rotation.row(i);
      r[3] = c.translation[i];
    } else {
      r[3] = 1;
    }
    w2c += fmt::format("{}[{}, {}, {}, {}]", i ? ", " : "", r[0], r[1], r[2], r[3]);
  }
  // GaussianAvatars' cameras.json entry (rotation = camera-to-world, position = centre, OpenCV
  // axes) plus the world-to-camera matrix and the principal point.
  return fmt::format(
      "{{\n  \"id\": 0,\n  \"img_name\": \"splatcast\",\n  \"width\": {},\n  \"height\": {},\n"
      "  \"position\": [{}, {}, {}],\n  \"rotation\": [{}, {}, {}],\n  \"fx\": {},\n  \"fy\": {},\n"
      "  \"cx\": {},\n  \"cy\": {},\n  \"fovy_degrees\": {},\n  \"convention\": \"opencv\",\n"
      "  \"world_to_camera\": [{}]\n}}\n",
      c.width, c.height, pos.x(), pos.y(), pos.z(), row(c2w.row(0)), row(c2w.row(1)),
      row(c2w.row(2)), c.fx, c.fy, c.cx, c.cy, c.FovYDegrees(), w2c);
}

int RunExport(const ExportArgs& ea) {
  SceneArgs args = ea.scene;
  args.renderer = "cpu";  // nothing is rendered
  auto session = OpenSession(args);
  if (!session) return Fail(session.error().ToString());
  Session& s = **session;
  if (ea.frame < 0 || ea.frame >= s.Frames())
    return Fail(fmt::format("--frame {} outside [0, {})", ea.frame, s.Frames()));
  if (auto st = s.Pose(ea.frame); !st) return Fail(st.error().ToString());
  const avatar::Avatar& av = s.animated ? s.animated->avatar() : *s.still;
  const auto ply = av.ToWorldPly();
  if (auto st = formats::WriteGaussianPly(ea.out, ply); !st) return Fail(st.error().ToString());
  std::string json_path = ea.camera_json;
  if (json_path.empty()) json_path = fs::path(ea.out).replace_extension(".camera.json").string();
  if (auto st = core::WriteFileText(json_path, CameraJson(s.Camera())); !st)
    return Fail(st.error().ToString());
  std::printf("wrote %lld Gaussians (SH degree %d) to %s and the camera to %s\n",
              (long long)ply.count, ply.sh_degree, ea.out.c_str(), json_path.c_str());
  return 0;
}

void RegisterRender(CLI::App& app) {
  auto ra = std::make_shared<RenderArgs>();
  auto* sub = app.add_subcommand(
      "render",
      "Render an avatar driven by a FLAME sequence (or an ARKit recording through a mapper) to "
      "an mp4/mkv (H.264) or a folder of PNGs");
  AddSceneOptions(sub, ra->scene);
  sub->add_option("--out", ra->out, "output .mp4/.mkv/.mov, or a folder for frame_NNNNN.png")
      ->required();
  sub->add_option("--fps", ra->fps, "frame rate (default: the recording's, else 30)");
  sub->add_option("--start", ra->start, "first frame of the sequence")->capture_default_str();
  sub->add_option("--frames", ra->frames, "number of frames (default: all)");
  sub->add_option("--step", ra->step, "use every n-th frame")->capture_default_str();
  sub->add_option("--turntable", ra->turntable, "degrees of yaw to sweep over the clip")
      ->capture_default_str();
  sub->add_option("--crf", ra->crf, "x264 quality (lower = better)")->capture_default_str();
  sub->add_option("--renderer", ra->scene.renderer,
                  "auto (OpenGL compute on a GPU, else the CPU renderer), gl (OpenGL on any "
                  "device, llvmpipe included), cpu")
      ->check(CLI::IsMember({"auto", "gl", "cpu"}))
      ->capture_default_str();
  SetAction(sub, [ra] { return RunRender(*ra); });

  auto ea = std::make_shared<ExportArgs>();
  auto* ex = app.add_subcommand(
      "export-ply",
      "Write the posed Gaussians of one frame as a standard INRIA 3DGS .ply (log scales, logit "
      "opacity, unit quaternions) and the camera as JSON");
  AddSceneOptions(ex, ea->scene);
  ex->add_option("--out", ea->out, "output .ply")->required();
  ex->add_option("--camera-json", ea->camera_json, "camera JSON (default: <out>.camera.json)");
  ex->add_option("--frame", ea->frame, "frame of the sequence")->capture_default_str();
  SetAction(ex, [ea] { return RunExport(*ea); });
}

const CommandRegistrar kRegistrar("render", &RegisterRender);

}  // namespace
}  // namespace splatcast::cli
