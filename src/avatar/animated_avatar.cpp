#include <splatcast/avatar/animated_avatar.h>

#include <chrono>
#include <string>

namespace splatcast::avatar {

AnimatedAvatar::AnimatedAvatar(Avatar avatar, std::shared_ptr<const flame::FlameModel> model)
    : avatar_(std::move(avatar)), model_(model), poser_(model),
      vertices_(size_t(model->NumVertices()) * 3, 0.0f) {}

Result<std::unique_ptr<AnimatedAvatar>> AnimatedAvatar::Create(
    Avatar avatar, std::shared_ptr<const flame::FlameModel> model) {
  if (!model) return Unexpected(ErrorCode::kInvalidArgument, "avatar: no FLAME model");
  if (!avatar.bound())
    return Unexpected(ErrorCode::kInvalidArgument,
                      "avatar: a static scene (no binding_0 / flame_param.npz) cannot be animated");
  if (model->NumFaces() != avatar.num_faces())
    return Unexpected(ErrorCode::kInvalidArgument,
                      "avatar: FLAME model has " + std::to_string(model->NumFaces()) +
                          " faces but the avatar was bound against " +
                          std::to_string(avatar.num_faces()));
  const FlameSequence& p = avatar.flame_param();
  std::vector<float> offset = p.static_offset;
  const size_t nv3 = size_t(model->NumVertices()) * 3;
  if (!offset.empty() && offset.size() < nv3) offset.resize(nv3, 0.0f);  // GA pads the teeth
  if (offset.size() > nv3)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "avatar: static_offset has " + std::to_string(offset.size() / 3) +
                          " vertices, the model " + std::to_string(model->NumVertices()));
  std::vector<float> shape = p.shape;
  if (shape.size() > size_t(model->NumShape())) shape.resize(size_t(model->NumShape()));
  std::unique_ptr<AnimatedAvatar> a(new AnimatedAvatar(std::move(avatar), model));
  SPLATCAST_RETURN_IF_ERROR(a->poser_.SetIdentity(shape, offset));
  return a;
}

Status AnimatedAvatar::SetFrame(std::span<const float> expr, std::span<const float> pose,
                                std::span<const float> translation, scene::ThreadPool* pool) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  if (expr.size() > size_t(model_->NumExpr())) expr = expr.first(size_t(model_->NumExpr()));
  SPLATCAST_RETURN_IF_ERROR(poser_.Pose(expr, pose, translation, vertices_));
  const auto t1 = Clock::now();
  const auto& f = model_->faces;
  SPLATCAST_RETURN_IF_ERROR(
      avatar_.Update(vertices_, std::span<const int32_t>(f.data(), size_t(f.size())), pool));
  const auto t2 = Clock::now();
  flame_ms_ = std::chrono::duration<double, std::milli>(t1 - t0).count();
  binding_ms_ = std::chrono::duration<double, std::milli>(t2 - t1).count();
  return Ok();
}

Status AnimatedAvatar::PoseMesh(std::span<const float> expr, std::span<const float> pose,
                                std::span<const float> translation) {
  const auto t0 = std::chrono::steady_clock::now();
  if (expr.size() > size_t(model_->NumExpr())) expr = expr.first(size_t(model_->NumExpr()));
  SPLATCAST_RETURN_IF_ERROR(poser_.Pose(expr, pose, translation, vertices_));
  flame_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  binding_ms_ = 0;
  return Ok();
}

Status AnimatedAvatar::SetFrame(const FlameSequence& s, int t, scene::ThreadPool* pool) {
  if (t < 0 || t >= s.frames)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "avatar: frame " + std::to_string(t) + " outside [0, " + std::to_string(s.frames) + ")");
  return SetFrame(s.Expr(t), s.Pose(t), s.Translation(t), pool);
}

}  // namespace splatcast::avatar
