// GaussianAvatars avatar: Gaussians bound to FLAME triangles (reference/gaussianavatars-flame.md
// §1.2, §2). Loads `point_cloud.ply` (+ `flame_param.npz` beside it), or a plain INRIA 3DGS
// `.ply` as a static scene. Per frame, from the posed mesh: face frames, scales and centroids,
// then the world mean, rotation and scale of every Gaussian, written into a structure-of-arrays
// GaussianCloud, multithreaded and allocation-free.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <splatcast/core/result.h>
#include <splatcast/formats/ply.h>
#include <splatcast/scene/gaussian_cloud.h>
#include <splatcast/scene/thread_pool.h>

namespace splatcast::avatar {

// Per-frame FLAME parameters over time, as GaussianAvatars' flame_param.npz or a motion file
// (--motion_path): expr (T,E), rotation, neck_pose, jaw_pose (T,3), eyes_pose (T,6),
// translation (T,3); identity keys shape (S,) and static_offset ((1,V,3) or (V,3)).
struct FlameSequence {
  int frames = 0;
  int num_expr = 0;
  std::vector<float> expr;         // frames x num_expr
  std::vector<float> pose;         // frames x 15: rotation, neck, jaw, eyes (left, right)
  std::vector<float> translation;  // frames x 3
  std::vector<float> shape;        // identity, may be empty
  std::vector<float> static_offset;  // 3V or empty

  std::span<const float> Expr(int t) const {
    return {expr.data() + size_t(t) * num_expr, size_t(num_expr)};
  }
  std::span<const float> Pose(int t) const { return {pose.data() + size_t(t) * 15, 15}; }
  std::span<const float> Translation(int t) const {
    return {translation.data() + size_t(t) * 3, 3};
  }
};

// Reads the keys above. `expr` is required; missing pose/translation keys are zero; every
// present key must have T rows. Errors name the file, the key and the shape.
Result<FlameSequence> LoadFlameSequence(const std::string& path);
Status SaveFlameSequence(const std::string& path, const FlameSequence& sequence);

// FLAME 2023 + GaussianAvatars teeth: 9976 + 168 faces.
inline constexpr int kGaussianAvatarsFaceCount = 10144;

class Avatar {
 public:
  // `path` is a folder holding point_cloud.ply (and optionally flame_param.npz), or a .ply file.
  // The avatar is mesh-bound when the PLY has binding_0 and flame_param.npz exists beside it;
  // otherwise a static scene (bindings, if any, are then ignored with a warning). Bindings are
  // validated against `num_faces`, the face count of the mesh it will be posed with.
  static Result<Avatar> Load(const std::string& path, int num_faces = kGaussianAvatarsFaceCount);
  // From raw PLY values. num_faces > 0 makes a bound avatar (bindings checked against it);
  // 0 makes a static scene whose xyz/scale/rot are world-space.
  static Result<Avatar> FromGaussianPly(const formats::GaussianPly& ply, int num_faces,
                                        const std::string& what = "avatar");

  bool bound() const { return num_faces_ > 0; }
  int num_faces() const { return num_faces_; }
  size_t size() const { return binding_.size(); }
  // Gaussians dropped at load because an attribute was NaN or Inf.
  int64_t dropped_non_finite() const { return dropped_; }
  const std::vector<int32_t>& binding() const { return binding_; }
  // The FLAME parameters stored with the avatar (empty when none).
  const FlameSequence& flame_param() const { return flame_param_; }

  // The face-local Gaussians that Update transforms (activations applied: linear scales, unit
  // quaternions), for renderers that do the binding themselves (render_gl). Opacity and SH are
  // those of cloud().
  struct LocalGaussians {
    std::span<const float> x, y, z, sx, sy, sz, qw, qx, qy, qz;
  };
  LocalGaussians local() const {
    return {local_x_, local_y_, local_z_, local_sx_, local_sy_, local_sz_,
            local_qw_, local_qx_, local_qy_, local_qz_};
  }

  // World-space Gaussians: for a bound avatar as of the last Update, for a static scene always.
  const scene::GaussianCloud& cloud() const { return cloud_; }

  // Poses a bound avatar from mesh vertices (3V floats) and faces (3F indices, num_faces() of
  // them). Allocation-free after the first call.
  // kInvalidArgument on a wrong size, an index out of range, or a non-finite vertex.
  // Degenerate (zero-area) faces get the identity frame and their scale k, so nothing is NaN.
  Status Update(std::span<const float> vertices, std::span<const int32_t> faces,
                scene::ThreadPool* pool = nullptr);

  // The posed (or static) Gaussians as raw INRIA values, activations inverted: log scales,
  // logit opacity, normalised quaternions, f_dc / channel-major f_rest. No binding.
  formats::GaussianPly ToWorldPly() const;

 private:
  int num_faces_ = 0;
  int64_t dropped_ = 0;
  FlameSequence flame_param_;
  std::vector<int32_t> binding_;
  // Local (face-frame) parameters with activations applied once at load.
  std::vector<float> local_x_, local_y_, local_z_;
  std::vector<float> local_sx_, local_sy_, local_sz_;       // exp(scale)
  std::vector<float> local_qw_, local_qx_, local_qy_, local_qz_;  // normalised
  // Per-face frame of the current pose: rotation (row-major 3x3), unit quaternion, scale,
  // centroid; 17 floats per face.
  std::vector<float> face_frames_;
  scene::GaussianCloud cloud_;
};

}  // namespace splatcast::avatar
