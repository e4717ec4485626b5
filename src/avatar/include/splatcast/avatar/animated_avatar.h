// An Avatar driven by FLAME parameters: FLAME forward pass (flame::FlamePoser) then binding.
// The per-frame path allocates nothing.
#pragma once

#include <memory>
#include <span>

#include <splatcast/avatar/avatar.h>
#include <splatcast/flame/forward.h>
#include <splatcast/flame/model.h>

namespace splatcast::avatar {

class AnimatedAvatar {
 public:
  // The model's face count must equal the avatar's; the identity (shape, static_offset) comes
  // from the avatar's flame_param.npz. A static_offset for FLAME without teeth is zero-padded.
  static Result<std::unique_ptr<AnimatedAvatar>> Create(
      Avatar avatar, std::shared_ptr<const flame::FlameModel> model);

  // One frame: expr (<= model expression count), pose (15), translation (3).
  Status SetFrame(std::span<const float> expr, std::span<const float> pose,
                  std::span<const float> translation, scene::ThreadPool* pool = nullptr);
  // FLAME only: updates vertices() but not cloud(), for renderers that bind on the GPU
  // (render_gl::GlRenderer::RenderAvatar). last_binding_ms() is 0 after it.
  Status PoseMesh(std::span<const float> expr, std::span<const float> pose,
                  std::span<const float> translation);
  // Row t of a sequence (kInvalidArgument when out of range).
  Status SetFrame(const FlameSequence& sequence, int t, scene::ThreadPool* pool = nullptr);

  const Avatar& avatar() const { return avatar_; }
  const scene::GaussianCloud& cloud() const { return avatar_.cloud(); }
  const flame::FlameModel& model() const { return *model_; }
  std::span<const float> vertices() const { return vertices_; }
  double last_flame_ms() const { return flame_ms_; }
  double last_binding_ms() const { return binding_ms_; }

 private:
  AnimatedAvatar(Avatar avatar, std::shared_ptr<const flame::FlameModel> model);

  Avatar avatar_;
  std::shared_ptr<const flame::FlameModel> model_;
  flame::FlamePoser poser_;
  std::vector<float> vertices_;
  double flame_ms_ = 0, binding_ms_ = 0;
};

}  // namespace splatcast::avatar
