#include <splatcast/image/metrics.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace splatcast::image {
namespace {

Status CheckPair(const core::Image& a, const core::Image& b) {
  if (a.Empty() || b.Empty())
    return Unexpected(ErrorCode::kInvalidArgument, "metrics: empty image");
  if (a.width != b.width || a.height != b.height || a.channels != b.channels)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "metrics: images differ: " + std::to_string(a.width) + "x" +
                          std::to_string(a.height) + "x" + std::to_string(a.channels) + " vs " +
                          std::to_string(b.width) + "x" + std::to_string(b.height) + "x" +
                          std::to_string(b.channels));
  if (a.pixels.size() != size_t(a.width) * a.height * a.channels ||
      b.pixels.size() != a.pixels.size())
    return Unexpected(ErrorCode::kInvalidArgument, "metrics: pixel buffer size mismatch");
  return Ok();
}

int ColourChannels(const core::Image& img) { return img.channels == 4 ? 3 : img.channels; }

std::vector<float> Planes(const core::Image& img) {
  const int cc = ColourChannels(img);
  const size_t n = size_t(img.width) * img.height;
  std::vector<float> out(n * size_t(cc));
  for (size_t p = 0; p < n; ++p)
    for (int c = 0; c < cc; ++c) out[size_t(c) * n + p] = img.pixels[p * size_t(img.channels) + size_t(c)];
  return out;
}

// Separable "valid" Gaussian filter of one plane: output (w - 10) x (h - 10).
void FilterValid(const double* in, int w, int h, const double* k, std::vector<double>& tmp,
                 std::vector<double>& out) {
  const int r = kSsimWindow;
  const int ow = w - r + 1, oh = h - r + 1;
  tmp.assign(size_t(ow) * h, 0.0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < ow; ++x) {
      double s = 0;
      for (int i = 0; i < r; ++i) s += k[i] * in[size_t(y) * w + x + i];
      tmp[size_t(y) * ow + x] = s;
    }
  out.assign(size_t(ow) * oh, 0.0);
  for (int y = 0; y < oh; ++y)
    for (int x = 0; x < ow; ++x) {
      double s = 0;
      for (int i = 0; i < r; ++i) s += k[i] * tmp[size_t(y + i) * ow + x];
      out[size_t(y) * ow + x] = s;
    }
}

}  // namespace

Result<double> PsnrPlanar(std::span<const float> a, std::span<const float> b, double peak) {
  if (a.size() != b.size() || a.empty())
    return Unexpected(ErrorCode::kInvalidArgument, "metrics: PSNR inputs differ in size or are empty");
  double se = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = double(a[i]) - double(b[i]);
    se += d * d;
  }
  if (se == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(peak * peak / (se / double(a.size())));
}

Result<double> SsimPlanar(std::span<const float> a, std::span<const float> b, int w, int h,
                          int channels, double dynamic_range) {
  if (w < kSsimWindow || h < kSsimWindow)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "metrics: SSIM needs at least 11x11 pixels, got " + std::to_string(w) + "x" +
                          std::to_string(h));
  const size_t n = size_t(w) * h;
  if (channels < 1 || a.size() != n * size_t(channels) || b.size() != a.size())
    return Unexpected(ErrorCode::kInvalidArgument, "metrics: SSIM plane sizes do not match");
  double k[kSsimWindow];
  double ksum = 0;
  for (int i = 0; i < kSsimWindow; ++i) {
    const double x = i - kSsimWindow / 2;
    k[i] = std::exp(-x * x / (2 * kSsimSigma * kSsimSigma));
    ksum += k[i];
  }
  for (double& v : k) v /= ksum;
  const double c1 = std::pow(0.01 * dynamic_range, 2), c2 = std::pow(0.03 * dynamic_range, 2);
  std::vector<double> x(n), y(n), xx(n), yy(n), xy(n), tmp;
  std::vector<double> mx, my, sxx, syy, sxy;
  double total = 0;
  for (int c = 0; c < channels; ++c) {
    for (size_t p = 0; p < n; ++p) {
      x[p] = a[size_t(c) * n + p];
      y[p] = b[size_t(c) * n + p];
      xx[p] = x[p] * x[p];
      yy[p] = y[p] * y[p];
      xy[p] = x[p] * y[p];
    }
    FilterValid(x.data(), w, h, k, tmp, mx);
    FilterValid(y.data(), w, h, k, tmp, my);
    FilterValid(xx.data(), w, h, k, tmp, sxx);
    FilterValid(yy.data(), w, h, k, tmp, syy);
    FilterValid(xy.data(), w, h, k, tmp, sxy);
    double sum = 0;
    for (size_t i = 0; i < mx.size(); ++i) {
      const double ux = mx[i], uy = my[i];
      const double vx = sxx[i] - ux * ux, vy = syy[i] - uy * uy, cxy = sxy[i] - ux * uy;
      sum += ((2 * ux * uy + c1) * (2 * cxy + c2)) / ((ux * ux + uy * uy + c1) * (vx + vy + c2));
    }
    total += sum / double(mx.size());
  }
  return total / channels;
}

Result<double> Psnr(const core::Image& a, const core::Image& b) {
  SPLATCAST_RETURN_IF_ERROR(CheckPair(a, b));
  const auto pa = Planes(a), pb = Planes(b);
  return PsnrPlanar(pa, pb, 255.0);
}

Result<double> Ssim(const core::Image& a, const core::Image& b) {
  SPLATCAST_RETURN_IF_ERROR(CheckPair(a, b));
  const auto pa = Planes(a), pb = Planes(b);
  return SsimPlanar(pa, pb, a.width, a.height, ColourChannels(a), 255.0);
}

double TemporalStability::Itf() const {
  if (pairs_ == 0) return 0.0;
  if (identical_ == pairs_) return std::numeric_limits<double>::infinity();
  return psnr_sum_ / (pairs_ - identical_);
}

Status TemporalStability::Add(const core::Image& frame) {
  if (!previous_.Empty()) {
    SPLATCAST_ASSIGN_OR_RETURN(double s, Ssim(previous_, frame));
    SPLATCAST_ASSIGN_OR_RETURN(double p, Psnr(previous_, frame));
    ssim_sum_ += s;
    if (std::isinf(p)) {
      ++identical_;
    } else {
      psnr_sum_ += p;
    }
    ++pairs_;
  }
  previous_ = frame;
  return Ok();
}

}  // namespace splatcast::image
