// CPU tile rasterizer: preprocess (parallel over Gaussians) -> stable depth radix sort ->
// per-tile lists (parallel count + scatter, which keeps depth order with ties by index) ->
// blend (parallel over tiles, heaviest first, SIMD over pixels) -> output.
// All buffers are members that only grow, so a steady stream of frames allocates nothing.
#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>

#include <splatcast/render/renderer.h>

#include "cpu_internal.h"

namespace splatcast::render {
namespace {

using cpu::Splat;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

using cpu::kCulled;

inline uint8_t To8(float x) {
  x = x < 0.0f ? 0.0f : (x > 1.0f ? 1.0f : x);
  return uint8_t(x * 255.0f + 0.5f);
}

class CpuRenderer final : public Renderer {
 public:
  explicit CpuRenderer(const CpuRendererOptions& options)
      : path_(PickPath(options)), alpha_cull_(options.alpha_cull) {
    if (options.pool) {
      pool_ = options.pool;
    } else {
      own_pool_ = std::make_unique<scene::ThreadPool>(options.threads);
      pool_ = own_pool_.get();
    }
    blend_state_.resize(size_t(pool_->size()));
  }

  std::string_view Name() const override {
    return path_ == Path::kAvx512 ? "cpu-avx512" : path_ == Path::kAvx2 ? "cpu-avx2" : "cpu-scalar";
  }
  const RenderStats& LastStats() const override { return stats_; }

  Status Render(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                const RenderOptions& options, const RenderTarget& target) override;

 private:
  void Preprocess(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                  const RenderOptions& options);
  void SortAndBin();
  void Blend(const scene::Camera& camera, const RenderOptions& options, const RenderTarget& t);
  void BlendTile(uint32_t tile, int worker, const float bg[3], const RenderTarget& target);

  enum class Path { kScalar, kAvx2, kAvx512 };
  static Path PickPath(const CpuRendererOptions& o) {
    if (!o.allow_simd || o.simd == CpuSimd::kScalar) return Path::kScalar;
    if (o.simd != CpuSimd::kAvx2 && cpu::HasAvx512()) return Path::kAvx512;
    return cpu::HasAvx2() ? Path::kAvx2 : Path::kScalar;
  }

  const Path path_;
  const bool alpha_cull_;
  std::unique_ptr<scene::ThreadPool> own_pool_;
  scene::ThreadPool* pool_ = nullptr;
  RenderStats stats_;

  int width_ = 0, height_ = 0, tiles_x_ = 0, tiles_y_ = 0;
  std::vector<Splat> splats_;         // per input Gaussian
  std::vector<uint32_t> keys_;        // depth bits, or kCulled
  std::vector<int64_t> non_finite_;   // per worker
  std::vector<uint32_t> chunk_visible_;  // survivors per preprocess chunk
  std::vector<uint32_t> sort_keys_[2], sort_vals_[2];
  std::vector<Splat> sorted_;          // visible splats in depth order
  std::vector<uint32_t> tile_counts_;  // [chunk][tile]
  std::vector<uint32_t> tile_start_;   // tiles + 1
  std::vector<uint32_t> pairs_;        // position in sorted_ per (tile, Gaussian), tile-major
  static constexpr int kBlock = 4;     // blend task: kBlock x kBlock tiles
  std::vector<uint32_t> block_order_;  // blend tasks, heaviest first
  std::vector<uint32_t> block_pairs_;  // pairs per block
  std::vector<int64_t> evals_;         // per worker
  std::vector<std::unique_ptr<cpu::TileState>> blend_state_;
};

Status CpuRenderer::Render(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                           const RenderOptions& options, const RenderTarget& target) {
  const auto t0 = Clock::now();
  SPLATCAST_RETURN_IF_ERROR(ValidateImageSize(camera.width, camera.height));
  SPLATCAST_RETURN_IF_ERROR(camera.Validate());
  SPLATCAST_RETURN_IF_ERROR(cloud.Validate());
  if (!target.frame && !target.image)
    return Unexpected(ErrorCode::kInvalidArgument, "render: no frame buffer or image to write");
  if (target.image && target.image->channels != 3 && target.image->channels != 4)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render: image must have 3 or 4 channels, got " +
                          std::to_string(target.image->channels));
  if (!options.background.allFinite() || !std::isfinite(options.scale_modifier))
    return Unexpected(ErrorCode::kInvalidArgument, "render: background or scale modifier not finite");

  width_ = camera.width;
  height_ = camera.height;
  tiles_x_ = (width_ + kTileSize - 1) / kTileSize;
  tiles_y_ = (height_ + kTileSize - 1) / kTileSize;
  stats_ = RenderStats{};
  stats_.gaussians = int64_t(cloud.size());

  Preprocess(cloud, camera, options);
  const auto t1 = Clock::now();
  SortAndBin();
  const auto t2 = Clock::now();
  Blend(camera, options, target);
  const auto t3 = Clock::now();
  stats_.preprocess_ms = Ms(t0, t1);
  stats_.sort_ms = Ms(t1, t2);
  stats_.blend_ms = Ms(t2, t3);
  stats_.total_ms = Ms(t0, t3);
  return Ok();
}

void CpuRenderer::Preprocess(const scene::GaussianCloud& cloud, const scene::Camera& cam,
                             const RenderOptions& options) {
  const size_t n = cloud.size();
  splats_.resize(n);
  keys_.resize(n);
  non_finite_.assign(size_t(pool_->size()), 0);
  const Eigen::Matrix3f& w = cam.rotation;
  const Eigen::Vector3f& tr = cam.translation;
  const Eigen::Vector3f campos = cam.Position();
  const float tan_x = cam.TanHalfFovX(), tan_y = cam.TanHalfFovY();
  const float lim_x = 1.3f * tan_x, lim_y = 1.3f * tan_y;
  const float fx = cam.fx, fy = cam.fy;
  // Reference pixel convention: u = fx*x/z + W/2 - 0.5 at integer pixel coordinates.
  const float ox = cam.cx - 0.5f, oy = cam.cy - 0.5f;
  const int deg = cloud.sh_degree, kcoef = cloud.ShCount();
  const float gx = float(tiles_x_), gy = float(tiles_y_);
  const float modifier = options.scale_modifier;

  cpu::PreprocessParams pp;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pp.w[r * 3 + c] = w(r, c);
    pp.t[r] = tr[r];
    pp.campos[r] = campos[r];
  }
  pp.fx = fx;
  pp.fy = fy;
  pp.ox = ox;
  pp.oy = oy;
  pp.lim_x = lim_x;
  pp.lim_y = lim_y;
  pp.grid_x = gx;
  pp.grid_y = gy;
  pp.width = width_;
  pp.height = height_;
  pp.modifier = modifier;
  pp.alpha_cull = alpha_cull_;
  (void)deg;
  (void)kcoef;
  pool_->ParallelRange(int64_t(n), 2048, [&](int64_t begin, int64_t end, int worker) {
    non_finite_[size_t(worker)] +=
        path_ != Path::kScalar ? cpu::PreprocessAvx2(pp, cloud, begin, end, splats_.data(), keys_.data())
              : cpu::PreprocessScalar(pp, cloud, begin, end, splats_.data(), keys_.data());
  });
  for (int64_t b : non_finite_) stats_.dropped_non_finite += b;
}

void CpuRenderer::SortAndBin() {
  const size_t n = keys_.size();
  for (auto* v : {&sort_keys_[0], &sort_keys_[1], &sort_vals_[0], &sort_vals_[1]}) v->resize(n);
  // Compact the survivors in index order (parallel count, scan, write) ...
  const int compact_chunks = std::max(1, std::min<int>(pool_->size() * 2, int(n / 4096) + 1));
  const size_t cper = (n + size_t(compact_chunks) - 1) / size_t(compact_chunks);
  chunk_visible_.assign(size_t(compact_chunks) + 1, 0);
  pool_->ParallelFor(compact_chunks, [&](int64_t c, int) {
    const size_t b = size_t(c) * cper, e = std::min(n, b + cper);
    uint32_t count = 0;
    for (size_t i = b; i < e; ++i) count += keys_[i] != kCulled;
    chunk_visible_[size_t(c) + 1] = count;
  });
  for (int c = 0; c < compact_chunks; ++c) chunk_visible_[size_t(c) + 1] += chunk_visible_[size_t(c)];
  pool_->ParallelFor(compact_chunks, [&](int64_t c, int) {
    const size_t b = size_t(c) * cper, e = std::min(n, b + cper);
    uint32_t o = chunk_visible_[size_t(c)];
    for (size_t i = b; i < e; ++i) {
      if (keys_[i] == kCulled) continue;
      sort_keys_[0][o] = keys_[i];
      sort_vals_[0][o] = uint32_t(i);
      ++o;
    }
  });
  const size_t m = chunk_visible_[size_t(compact_chunks)];
  stats_.visible = int64_t(m);
  // ... then a stable LSD radix sort on the depth bits: equal depths keep index order, as the
  // reference's stable (tile, depth) sort does. Passes whose byte is constant are skipped.
  std::array<std::array<uint32_t, 256>, 4> hist{};
  for (size_t i = 0; i < m; ++i) {
    const uint32_t k = sort_keys_[0][i];
    ++hist[0][k & 255];
    ++hist[1][(k >> 8) & 255];
    ++hist[2][(k >> 16) & 255];
    ++hist[3][k >> 24];
  }
  int src = 0;
  for (int pass = 0; pass < 4; ++pass) {
    auto& h = hist[size_t(pass)];
    const int shift = pass * 8;
    if (m == 0 || h[(sort_keys_[src][0] >> shift) & 255] == m) continue;
    uint32_t offset[256];
    uint32_t sum = 0;
    for (int b = 0; b < 256; ++b) {
      offset[b] = sum;
      sum += h[size_t(b)];
    }
    const uint32_t* ks = sort_keys_[src].data();
    const uint32_t* vs = sort_vals_[src].data();
    uint32_t* kd = sort_keys_[1 - src].data();
    uint32_t* vd = sort_vals_[1 - src].data();
    for (size_t i = 0; i < m; ++i) {
      const uint32_t o = offset[(ks[i] >> shift) & 255]++;
      kd[o] = ks[i];
      vd[o] = vs[i];
    }
    src = 1 - src;
  }
  // Per-tile lists: chunks of the depth-sorted list gather their splats into depth order (so
  // that everything downstream reads sequentially) and count their tiles, an exclusive scan over
  // (tile, chunk) gives each chunk its place, and the scatter keeps depth order inside a tile.
  sorted_.resize(m);
  const uint32_t* order = sort_vals_[src].data();
  const int tiles = tiles_x_ * tiles_y_;
  const int chunks = std::max(1, std::min<int>(pool_->size() * 2, int(m / 1024) + 1));
  tile_counts_.assign(size_t(chunks) * tiles, 0);
  const size_t per = (m + size_t(chunks) - 1) / size_t(chunks);
  pool_->ParallelFor(chunks, [&](int64_t c, int) {
    uint32_t* counts = &tile_counts_[size_t(c) * tiles];
    const size_t b = size_t(c) * per, e = std::min(m, b + per);
    for (size_t k = b; k < e; ++k) {
      // The reads are scattered and the tile loops below branch on them: fetch ahead.
      if (k + 16 < e) __builtin_prefetch(&splats_[order[k + 16]]);
      if (k + 16 < e) __builtin_prefetch(reinterpret_cast<const char*>(&splats_[order[k + 16]]) + 47);
      const Splat& s = sorted_[k] = splats_[order[k]];
      const int tx0 = s.x0 / kTileSize, tx1 = (s.x1 - 1) / kTileSize;
      const int ty0 = s.y0 / kTileSize, ty1 = (s.y1 - 1) / kTileSize;
      for (int ty = ty0; ty <= ty1; ++ty)
        for (int tx = tx0; tx <= tx1; ++tx) ++counts[ty * tiles_x_ + tx];
    }
  });
  tile_start_.resize(size_t(tiles) + 1);
  uint32_t total = 0;
  for (int t = 0; t < tiles; ++t) {
    tile_start_[size_t(t)] = total;
    for (int c = 0; c < chunks; ++c) {
      uint32_t& cnt = tile_counts_[size_t(c) * tiles + t];
      const uint32_t here = cnt;
      cnt = total;  // becomes this chunk's write cursor
      total += here;
    }
  }
  tile_start_[size_t(tiles)] = total;
  stats_.pairs = total;
  pairs_.resize(total);
  pool_->ParallelFor(chunks, [&](int64_t c, int) {
    uint32_t* cursor = &tile_counts_[size_t(c) * tiles];
    const size_t b = size_t(c) * per, e = std::min(m, b + per);
    for (size_t k = b; k < e; ++k) {
      const Splat& s = sorted_[k];
      const int tx0 = s.x0 / kTileSize, tx1 = (s.x1 - 1) / kTileSize;
      const int ty0 = s.y0 / kTileSize, ty1 = (s.y1 - 1) / kTileSize;
      for (int ty = ty0; ty <= ty1; ++ty)
        for (int tx = tx0; tx <= tx1; ++tx) pairs_[cursor[ty * tiles_x_ + tx]++] = uint32_t(k);
    }
  });
  // Blend tasks are blocks of kBlock x kBlock tiles, walked row by row inside, so that a core
  // finds most of a tile's splats in its cache from the neighbouring tiles; blocks go heaviest
  // first (by pair count), so that the dynamic schedule ends with small tasks.
  const int bx = (tiles_x_ + kBlock - 1) / kBlock, by = (tiles_y_ + kBlock - 1) / kBlock;
  block_order_.resize(size_t(bx) * by);
  block_pairs_.assign(size_t(bx) * by, 0);
  for (int t = 0; t < tiles; ++t) {
    const int b = (t / tiles_x_) / kBlock * bx + (t % tiles_x_) / kBlock;
    block_pairs_[size_t(b)] += tile_start_[size_t(t) + 1] - tile_start_[size_t(t)];
  }
  for (int b = 0; b < bx * by; ++b) block_order_[size_t(b)] = uint32_t(b);
  std::sort(block_order_.begin(), block_order_.end(), [&](uint32_t x, uint32_t y) {
    return block_pairs_[x] != block_pairs_[y] ? block_pairs_[x] > block_pairs_[y] : x < y;
  });
}

void CpuRenderer::BlendTile(uint32_t tile, int worker, const float bg[3],
                            const RenderTarget& target) {
  const int ox = int(tile % uint32_t(tiles_x_)) * kTileSize;
  const int oy = int(tile / uint32_t(tiles_x_)) * kTileSize;
  const int w = std::min(kTileSize, width_ - ox), h = std::min(kTileSize, height_ - oy);
  cpu::TileState* st = blend_state_[size_t(worker)].get();
  const uint32_t b = tile_start_[tile], e = tile_start_[tile + 1];
  const int count = int(e - b);
  const uint32_t* list = pairs_.data() + b;
  evals_[size_t(worker)] +=
      path_ == Path::kAvx512 ? cpu::BlendTileAvx512(sorted_.data(), list, count, ox, oy, w, h, st)
      : path_ == Path::kAvx2 ? cpu::BlendTileAvx2(sorted_.data(), list, count, ox, oy, w, h, st)
                             : cpu::BlendTileScalar(sorted_.data(), list, count, ox, oy, w, h, st);
  if (target.image && !target.frame && path_ == Path::kAvx512) {
    const int ch = target.image->channels;
    const size_t row_bytes = size_t(width_) * size_t(ch);
    cpu::WriteTileImageAvx512(st, w, h, bg, ch,
                              &target.image->pixels[size_t(oy) * row_bytes + size_t(ox) * size_t(ch)],
                              row_bytes);
    return;
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int i = y * kTileSize + x;
      const float t = st->t_final[i];
      const float r = st->r[i] + t * bg[0], g = st->g[i] + t * bg[1], bl = st->b[i] + t * bg[2];
      const size_t p = size_t(oy + y) * size_t(width_) + size_t(ox + x);
      if (target.frame) {
        float* out = &target.frame->color[p * 3];
        out[0] = r;
        out[1] = g;
        out[2] = bl;
        target.frame->transmittance[p] = t;
      }
      if (target.image) {
        const int ch = target.image->channels;
        uint8_t* out = &target.image->pixels[p * size_t(ch)];
        out[0] = To8(r);
        out[1] = To8(g);
        out[2] = To8(bl);
        if (ch == 4) out[3] = To8(1.0f - t);
      }
    }
  }
}

void CpuRenderer::Blend(const scene::Camera& camera, const RenderOptions& options,
                        const RenderTarget& target) {
  (void)camera;
  if (target.frame) target.frame->Resize(width_, height_);
  if (target.image) target.image->Resize(width_, height_, target.image->channels);
  evals_.assign(size_t(pool_->size()), 0);
  for (auto& s : blend_state_)
    if (!s) s = std::make_unique<cpu::TileState>();
  const float bg[3] = {options.background.x(), options.background.y(), options.background.z()};
  const int bx = (tiles_x_ + kBlock - 1) / kBlock;
  pool_->ParallelFor(int64_t(block_order_.size()), [&](int64_t task, int worker) {
    const int block = int(block_order_[size_t(task)]);
    const int tx0 = block % bx * kBlock, ty0 = block / bx * kBlock;
    for (int ty = ty0; ty < std::min(ty0 + kBlock, tiles_y_); ++ty)
      for (int tx = tx0; tx < std::min(tx0 + kBlock, tiles_x_); ++tx)
        BlendTile(uint32_t(ty * tiles_x_ + tx), worker, bg, target);
  });
  for (int64_t e : evals_) stats_.evaluations += e;
}

}  // namespace

std::unique_ptr<Renderer> CreateCpuRenderer(const CpuRendererOptions& options) {
  return std::make_unique<CpuRenderer>(options);
}

}  // namespace splatcast::render
