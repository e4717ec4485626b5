// Image quality metrics on 8-bit images (RGB or RGBA; alpha is ignored) and float planes.
//
// PSNR = 10 log10(peak^2 / MSE) over every colour channel of every pixel; +infinity for
// identical images. SSIM follows Wang, Bovik, Sheikh & Simoncelli (2004): an 11x11 Gaussian
// window with sigma 1.5 (normalised to sum 1), C1 = (0.01 L)^2, C2 = (0.03 L)^2, statistics over
// the "valid" window positions only (as the authors' MATLAB ssim_index: no padding), the mean
// SSIM map value per channel, averaged over the channels.
#pragma once

#include <cstdint>
#include <span>

#include <splatcast/core/image.h>
#include <splatcast/core/result.h>

namespace splatcast::image {

inline constexpr int kSsimWindow = 11;
inline constexpr double kSsimSigma = 1.5;

// kInvalidArgument when sizes or channel counts differ, or an image is empty.
Result<double> Psnr(const core::Image& a, const core::Image& b);
// Additionally kInvalidArgument when a side is shorter than the 11-pixel window.
Result<double> Ssim(const core::Image& a, const core::Image& b);

// Planar float versions: `channels` planes of width x height, values in [0, dynamic_range].
Result<double> PsnrPlanar(std::span<const float> a, std::span<const float> b, double peak);
Result<double> SsimPlanar(std::span<const float> a, std::span<const float> b, int width,
                          int height, int channels, double dynamic_range);

// Temporal stability of a rendered sequence, from adjacent frames t and t+1:
//   ISI = mean over t of SSIM(frame_t, frame_t+1)   (inter-frame SSIM)
//   ITF = mean of PSNR(frame_t, frame_t+1) over the pairs that differ (inter-frame
//         transformation fidelity). Identical pairs have PSNR = +infinity; they are EXCLUDED
//         from the mean, not capped, and counted apart (identical_pairs()), so that a method
//         that repeats frames (KNN) is not scored by an arbitrary cap. When every pair is
//         identical, ITF is +infinity (a still image).
// Higher means steadier. Feed frames one at a time; only the previous frame is kept.
class TemporalStability {
 public:
  Status Add(const core::Image& frame);
  int pairs() const { return pairs_; }
  int identical_pairs() const { return identical_; }
  double Isi() const { return pairs_ ? ssim_sum_ / pairs_ : 0.0; }
  double Itf() const;

 private:
  core::Image previous_;
  int pairs_ = 0, identical_ = 0;
  double ssim_sum_ = 0, psnr_sum_ = 0;
};

}  // namespace splatcast::image
