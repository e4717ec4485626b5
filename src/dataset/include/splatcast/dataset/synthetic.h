// The synthetic ARKit -> FLAME benchmark, standing in for NeRSemble + VHAP pairs.
//
// Each subject (seed) has its own identity and its own way of performing every blendshape:
//   - a per-blendshape gain, a mild power-law nonlinearity, a smooth spatial modulation of the
//     field over the face and a small rotation of its displacement directions;
//   - interactions: co-activated pairs (smile x jawOpen, blink x squint, funnel x pucker, ...)
//     saturate, and each blendshape drags a little of a neighbour along;
//   - its own jaw gains.
// The subject's mesh per frame is v_shaped = identity + sum of its personal displacements,
// posed with its jaw rotation through FLAME's LBS. The pseudo ground truth is what a tracker
// fits to that mesh: expression by least squares on the model's basis plus the jaw joint
// (mapper::ExpressionJawFitter on a vertex subset, warm-started), plus tracking noise.
//
// The ARKit input is either generated (blinks, speech-like jaw and lip motion with visemes,
// smiles with cheek/eye squint, brow raises, frowns, gaze, then ARKit's cross-talk, per-subject
// channel gains and bias, temporally correlated jitter, clamping) or a real recording, whose
// weights are taken as both the performed activation and the observed input.
//
// Reference meshes: neutral + 51 isolated blendshapes at weight 1 from a generic performer
// (zero shape, the model's own fields, no personal style), like EMAGE's hand-made meshes.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include <splatcast/core/result.h>
#include <splatcast/dataset/paired_dataset.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/flame/model.h>

namespace splatcast::dataset {

// The model's ground-truth ARKit fields (synth model keys arkit_fields, arkit_jaw, arkit_regions).
struct ArkitTruth {
  Eigen::MatrixXf fields;   // 3V' x 51, V' <= V (no teeth)
  Eigen::Matrix<float, 51, 3, Eigen::RowMajor> jaw;
  Eigen::MatrixXf regions;  // V' x 51
};
// Reads them from a loaded model's extras; kNotFound / kParse naming the key.
Result<ArkitTruth> ArkitTruthFromModel(const flame::FlameModel& model);

struct SyntheticOptions {
  uint64_t seed = 1;              // the subject
  int frames = 1800;              // generated input length (ignored with a recording)
  double fps = 30;
  const Frames* recording = nullptr;  // real ARKit input instead of the generator
  int fit_vertices = 1500;        // tracker's vertex subset
  double tracker_ridge = 1e-3;    // tracker's expression regularisation (relative, FitOptions)
  double expr_noise = 0.03;       // tracking noise on psi (temporally correlated), model units
  double jaw_noise = 0.004;       // radians
  double style = 1.0;             // scales every personal deviation (0 = the generic performer)
  bool show_progress = false;
};

// Generated true activations (T, 51) in [0, 1], and gaze (T, 2: pitch, yaw radians).
struct Performance {
  Eigen::MatrixXd activation;
  Eigen::MatrixXd gaze;
};
Performance GeneratePerformance(int frames, double fps, uint64_t seed);
// ARKit's view of an activation: cross-talk, per-subject gains and bias, jitter, clamp to [0,1].
Eigen::MatrixXd ObserveArkit(const Eigen::MatrixXd& activation, uint64_t seed);

// One subject's paired dataset (arkit = the observed ARKit input, FLAME keys = tracked ground
// truth, shape = the subject's identity).
Result<PairedDataset> GenerateSubject(const flame::FlameModel& model, const ArkitTruth& truth,
                                      const SyntheticOptions& options);

// The subject's identity (first 100 shape components ~ N(0, 1), the rest 0).
std::vector<float> SubjectShape(const flame::FlameModel& model, uint64_t seed);

// Neutral + 51 meshes of the generic performer, 3V' coordinates each (V' = the fields' vertices).
struct ReferenceMeshes {
  std::vector<double> neutral;
  std::vector<std::vector<double>> blendshapes;  // canonical order
};
Result<ReferenceMeshes> GenericReferenceMeshes(const flame::FlameModel& model,
                                               const ArkitTruth& truth);
// Neutral + 51 meshes of another performer, not the generic fields: a performer with its own
// style of every blendshape (drawn like a subject's, from seed `performer` on a stream no
// subject uses, deviations scaled by `style`), as EMAGE's meshes are another person's. A prior
// fitted to these is no oracle for the subjects. kInvalidArgument for style < 0.
Result<ReferenceMeshes> PerformerReferenceMeshes(const flame::FlameModel& model,
                                                 const ArkitTruth& truth, uint64_t performer,
                                                 double style = 1.0);
// Writes neutral.obj and <swiftName>.obj into `dir` (created), with the model's first faces.
Status WriteReferenceMeshes(const std::filesystem::path& dir, const flame::FlameModel& model,
                            const ReferenceMeshes& meshes);
// Reads them back (neutral.obj + the 51 names; Neutral.obj / Basis.obj also accepted).
Result<ReferenceMeshes> ReadReferenceMeshes(const std::filesystem::path& dir);

}  // namespace splatcast::dataset
