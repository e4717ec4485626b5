#include "frame_sources.h"

#include "phone_setup.h"

#include <chrono>

#include <splatcast/avatar/animated_avatar.h>
#include <splatcast/avatar/avatar.h>
#include <splatcast/core/log.h>
#include <splatcast/flame/model.h>
#include <splatcast/mapper/frame_mapper.h>
#include <splatcast/mapper/regressor.h>
#include <splatcast/render/renderer.h>
#include <splatcast/render_gl/gl_renderer.h>
#include <splatcast/scene/camera.h>
#include <splatcast/scene/thread_pool.h>
#include <splatcast/synth/head_model.h>

namespace splatcast::server {
namespace {

// mapper -> FLAME -> (binding) -> renderer, on the pipeline thread. On the GL backend the
// binding runs on the GPU: only the posed vertices are uploaded per frame.
class AvatarFrameSource final : public pipeline::FrameSource {
 public:
  AvatarFrameSource(std::unique_ptr<avatar::AnimatedAvatar> animated, mapper::FrameMapper mapper,
                    std::unique_ptr<scene::ThreadPool> pool, render_gl::Backend backend, float default_distance,
                    const std::string& background)
      : animated_(std::move(animated)), mapper_(std::move(mapper)), pool_(std::move(pool)),
        backend_(std::move(backend)), default_distance_(default_distance) {
    if (auto rgb = ParseHexColour(background)) options_.background = {(*rgb)[0], (*rgb)[1], (*rgb)[2]};
  }

  Status Render(const arkit::BlendshapeFrame& frame, const pipeline::ViewParams& view, int width, int height,
                core::Image* out) override {
    mapper_.Map(frame, flame_);
    const auto pose = flame_.FullPose();
    if (backend_.gl) {
      SPLATCAST_RETURN_IF_ERROR(animated_->PoseMesh(flame_.Expr(), pose, flame_.translation));
    } else {
      SPLATCAST_RETURN_IF_ERROR(animated_->SetFrame(flame_.Expr(), pose, flame_.translation, pool_.get()));
    }
    scene::OrbitCamera o;
    o.yaw_degrees = view.yaw_deg;
    o.pitch_degrees = view.pitch_deg;
    o.radius = view.distance > 0 ? view.distance : default_distance_;
    o.fovy_degrees = view.fov_deg > 0 ? view.fov_deg : kDefaultFovDeg;
    o.width = width;
    o.height = height;
    out->Resize(width, height, 3);
    if (backend_.gl) return backend_.gl->RenderAvatar(animated_->vertices(), o.ToCamera(), options_, {.image = out});
    return backend_.renderer->Render(animated_->cloud(), o.ToCamera(), options_, {.image = out});
  }

 private:
  std::unique_ptr<avatar::AnimatedAvatar> animated_;
  mapper::FrameMapper mapper_;
  std::unique_ptr<scene::ThreadPool> pool_;
  render_gl::Backend backend_;
  render::RenderOptions options_;
  mapper::FlameFrame flame_;
  float default_distance_;
};

// Without a trained mapper: the procedural head's own ground truth. Each ARKit blendshape's
// displacement field is projected onto the expression basis (least squares) and its jaw
// rotation taken as is, giving a linear ARKit -> [expr, jaw] map.
Result<mapper::Regressor> GroundTruthMapper(const flame::FlameModel& model) {
  auto gt = synth::ArkitGroundTruthFromExtras(model);
  if (!gt) {
    return Unexpected(gt.error().WithContext("no mapper given and the model has no ARKit ground truth"));
  }
  const Eigen::Index rows = gt->fields.rows();
  if (rows > model.exprdirs.rows() || model.NumExpr() == 0) {
    return Unexpected(ErrorCode::kInvalidArgument, "model: ground-truth fields do not fit the expression basis");
  }
  Eigen::MatrixXd e = model.exprdirs.topRows(rows).cast<double>();
  Eigen::MatrixXd f = gt->fields.cast<double>();
  Eigen::MatrixXd coeffs = (e.transpose() * e).ldlt().solve(e.transpose() * f);  // E x 51
  const int ne = std::min<int>(model.NumExpr(), mapper::kMaxExpr);
  Eigen::MatrixXd w(arkit::kNumMapped, ne + 3);
  w.leftCols(ne) = coeffs.topRows(ne).transpose();
  w.rightCols(3) = gt->jaw.cast<double>();
  return mapper::Regressor::FromLinear(w, Eigen::VectorXd::Zero(ne + 3));
}

}  // namespace

Result<std::unique_ptr<pipeline::FrameSource>> MakeFrameSource(const AvatarConfig& a, const ServerConfig& config) {
  if (a.source == "synthetic") return pipeline::CreateSyntheticFrameSource();
  auto t0 = std::chrono::steady_clock::now();
  std::string where = "avatar '" + a.id + "'";
  if (a.model.empty() || a.avatar_dir.empty()) {
    return Unexpected(ErrorCode::kInvalidArgument, where + ": source 'avatar' needs model and avatar_dir");
  }
  auto model = flame::LoadFlameModel(a.model);
  if (!model) return Unexpected(model.error().WithContext(where));
  auto shared = std::make_shared<const flame::FlameModel>(std::move(*model));
  auto av = avatar::Avatar::Load(a.avatar_dir, shared->NumFaces());
  if (!av) return Unexpected(av.error().WithContext(where));
  Result<mapper::Regressor> reg = a.mapper.empty() ? GroundTruthMapper(*shared) : mapper::Regressor::Load(a.mapper);
  if (!reg) return Unexpected(reg.error().WithContext(where));
  auto fm = mapper::FrameMapper::Create(std::move(*reg));
  if (!fm) return Unexpected(fm.error().WithContext(where));
  auto animated = avatar::AnimatedAvatar::Create(std::move(*av), shared);
  if (!animated) return Unexpected(animated.error().WithContext(where));
  float distance = DefaultDistance(a);
  auto pool = std::make_unique<scene::ThreadPool>(config.render_threads);
  // "auto" takes OpenGL only on a hardware GPU: llvmpipe would compete for the same cores.
  auto backend = render_gl::CreateRenderer(config.render_backend, {.pool = pool.get()});
  if (!backend) return Unexpected(backend.error().WithContext(where));
  if (backend->gl) {
    const auto& f = shared->faces;
    auto st = backend->gl->SetAvatar((*animated)->avatar(), std::span<const int32_t>(f.data(), size_t(f.size())),
                                     shared->NumVertices());
    if (!st) return Unexpected(st.error().WithContext(where));
  }
  std::string backend_name = backend->gl ? "gl: " + backend->gl->description() : "cpu";
  auto src = std::make_unique<AvatarFrameSource>(std::move(*animated), std::move(*fm), std::move(pool), std::move(*backend),
                                                 distance, a.background);
  SPLATCAST_LOG_INFO("server", "{}: Gaussian avatar from {} ({} mapper, renderer {}) ready in {} ms", where, a.avatar_dir,
                     a.mapper.empty() ? "ground-truth" : a.mapper, backend_name,
                     std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0).count());
  return std::unique_ptr<pipeline::FrameSource>(std::move(src));
}

}  // namespace splatcast::server
