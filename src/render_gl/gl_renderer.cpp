// The GL compute renderer. Per frame, all on the GPU with no read-back until the end:
//   [bound avatar: face frames -> world Gaussians]
//   preprocess (splat, depth bits, tiles touched) -> scan + compact the visible Gaussians
//   -> stable radix sort by depth (8 passes of 4 bits) -> scan of tiles touched in depth order
//   -> emit (blend tile, Gaussian) pairs for the tiles the alpha >= 1/255 ellipse meets
//   -> stable radix sort by tile id (ceil(bits / 4) passes), which gives the reference's
//   (tile, depth) order with ties by index -> tile ranges -> blend -> copy into a
//   persistently mapped read-back buffer (the PBO) + fence.
// Sorting by depth first (N keys) and then by tile (K pairs, few bits) costs 8N + 3K key moves
// instead of 11K-12K for the reference's 64-bit keys, with the same order.
// The pair count is only known on the GPU: pair buffers have a capacity, the emit pass drops
// what does not fit, and when the read-back count exceeds it the buffers grow and the frame is
// dispatched again from the resident inputs (once, on the frames where the count jumps).
#include <splatcast/render_gl/gl_renderer.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <unordered_map>
#include <vector>

#include <splatcast/core/log.h>

#include "gl_context.h"
#include "splatcast_gl_shaders.h"

namespace splatcast::render_gl {
namespace {

using Clock = std::chrono::steady_clock;
constexpr uint32_t kBlock = 2048;  // elements per scan / radix block: 256 invocations x 8
constexpr uint32_t kLocal = 256;
constexpr int kRadixBits = 4;
constexpr int kSlots = 8;          // uints in the Counts buffer
enum CountSlot { kVisible = 0, kPairs = 1, kNonFinite = 2, kEvaluations = 3 };
constexpr size_t kCountsBytes = kSlots * sizeof(uint32_t);

uint32_t Groups(uint64_t n, uint32_t per) { return uint32_t((n + per - 1) / per); }

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Program {
  GLuint id = 0;
  std::string name;
  std::unordered_map<std::string_view, GLint> locations;
};

struct Buffer {
  GLuint id = 0;
  size_t bytes = 0;
};

// Everything a frame's dispatches need, kept so that an overflowing frame can run again.
struct FrameParams {
  uint32_t n = 0;
  int sh_degree = 0;
  bool avatar = false;
  float w[9];
  float t[3], campos[3];
  float fx, fy, ox, oy, lim_x, lim_y;
  int width = 0, height = 0;
  int tiles_x = 0, tiles_y = 0;    // the reference's 16x16 tiles (rectangle clamp)
  int btiles_x = 0, btiles_y = 0;  // blend tiles (lists, ranges, blend work groups)
  float modifier = 1;
  float background[3];
  int outputs = 0;  // bit 0: 8-bit image, bit 1: float frame
};

}  // namespace

class GlRenderer::Impl {
 public:
  Impl(std::unique_ptr<GlContext> ctx, bool allow_subgroups, int blend_tile)
      : ctx_(std::move(ctx)), gl_(ctx_->gl()), allow_subgroups_(allow_subgroups),
        blend_tile_(blend_tile) {}
  ~Impl();

  Status Init();
  Status ValidateFrame(const scene::Camera& camera, const render::RenderOptions& options,
                       const render::RenderTarget& target);
  Status SubmitCloud(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                     const render::RenderOptions& options, const render::RenderTarget& target);
  Status SetAvatar(const avatar::Avatar& avatar, std::span<const int32_t> faces, int num_vertices);
  Status SubmitAvatar(std::span<const float> vertices, const scene::Camera& camera,
                      const render::RenderOptions& options, const render::RenderTarget& target);
  Status Collect(render::RenderStats* stats);
  GlContext& context() { return *ctx_; }
  bool subgroups() const { return subgroups_; }
  bool busy() const { return fence_ != nullptr; }
  // Sorts a fixed test set with the active programs and compares with std::stable_sort.
  bool SortMatchesStableSort();
  const std::string& sort_path() const { return sort_path_; }
  int64_t MaxGaussians(int sh_degree) const {
    const size_t per = std::max<size_t>(64, (1 + size_t(scene::ShCoefficientCount(sh_degree)) * 3) * 4);
    return int64_t(max_block_bytes_ / per);
  }

 private:
  Result<Program> Build(const std::string& name, const std::string& defines,
                        std::initializer_list<std::string_view> parts, bool subgroups = false);
  // The optional subgroup path: where GL_KHR_shader_subgroup offers arithmetic in compute
  // shaders, the sort's scans use subgroup scans, kept only if they sort a test set exactly
  // like std::stable_sort. Returns why not otherwise.
  std::string TrySubgroups();

  GLint Loc(Program& p, std::string_view name);
  void Uniform(Program& p, std::string_view name, GLuint v) { gl_.ProgramUniform1ui(p.id, Loc(p, name), v); }
  void UniformI(Program& p, std::string_view name, GLint v) { gl_.ProgramUniform1i(p.id, Loc(p, name), v); }
  void Use(Program& p) { gl_.UseProgram(p.id); }
  void Bind(GLuint binding, const Buffer& b) { gl_.BindBufferBase(GL_SHADER_STORAGE_BUFFER, binding, b.id); }
  void Dispatch(uint32_t groups_x, uint32_t groups_y = 1) {
    if (groups_x > 0 && groups_y > 0) gl_.DispatchCompute(groups_x, groups_y, 1);
    gl_.MemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
  }
  // Grows `b` to at least `bytes` (device-local, updatable with BufferSubData).
  void Ensure(Buffer& b, size_t bytes, bool exact = false);
  void SetCamera(const scene::Camera& camera, const render::RenderOptions& options,
                 const render::RenderTarget& target, FrameParams* p);
  void EnsureFrameBuffers();
  void RunFrame();
  void RadixSort(Buffer* keys, Buffer* vals, int slot, uint32_t cap, int bits, int* src);
  Status WaitFence();
  // kUnavailable when a buffer of n Gaussians would exceed what one shader storage block may
  // address (GL_MAX_SHADER_STORAGE_BLOCK_SIZE: 128 MiB on llvmpipe) or 32-bit indices.
  Status CheckSize(size_t n, int sh_coefficients) const;

  std::unique_ptr<GlContext> ctx_;
  const GlApi& gl_;
  bool allow_subgroups_ = true;
  int blend_tile_ = 8;
  Program bind_faces_, bind_gaussians_, preprocess_, scan_flags_, scan_gather_, scan_single_,
      scan_compact_, scan_emit_, radix_hist_, radix_scatter_, ranges_, raster_;

  // Inputs: a plain cloud (geom_, attr_) or the bound avatar (av_*).
  Buffer geom_, attr_;
  Buffer av_local_, av_attr_, av_binding_, av_faces_, av_verts_, av_frames_, av_world_;
  uint32_t av_n_ = 0, av_faces_count_ = 0, av_vertices_ = 0;
  int av_sh_degree_ = 0;
  bool has_avatar_ = false;
  // Per-Gaussian and per-pair work buffers.
  Buffer splats_, depth_, touched_, prefix_, sums_, keys_[2], vals_[2], pair_keys_[2],
      pair_vals_[2], hist_, ranges_buf_, out8_, outf_, counts_;
  uint32_t pair_cap_ = 0;
  // Read-back: counts, then the 8-bit image, then the float frame; persistently mapped.
  Buffer readback_;
  const uint8_t* mapped_ = nullptr;
  GLuint queries_[4] = {0, 0, 0, 0};
  size_t max_block_bytes_ = 0;
  bool subgroups_ = false;
  std::string sort_path_;

  FrameParams frame_;
  render::RenderTarget target_;
  GLsync fence_ = nullptr;
  int final_pairs_ = 0;  // which pair buffer holds the sorted pairs
  Clock::time_point submitted_;
};

GlRenderer::Impl::~Impl() {
  // Current on another thread (stay_current misuse): leave the objects to the context's end.
  if (!ctx_->MakeCurrent()) return;
  if (fence_) gl_.DeleteSync(fence_);
  if (mapped_) gl_.UnmapNamedBuffer(readback_.id);
  for (Buffer* b : {&geom_, &attr_, &av_local_, &av_attr_, &av_binding_, &av_faces_, &av_verts_,
                    &av_frames_, &av_world_, &splats_, &depth_, &touched_, &prefix_, &sums_,
                    &keys_[0], &keys_[1], &vals_[0], &vals_[1], &pair_keys_[0], &pair_keys_[1],
                    &pair_vals_[0], &pair_vals_[1], &hist_, &ranges_buf_, &out8_, &outf_,
                    &counts_, &readback_})
    if (b->id) gl_.DeleteBuffers(1, &b->id);
  if (queries_[0]) gl_.DeleteQueries(4, queries_);
  for (Program* p : {&bind_faces_, &bind_gaussians_, &preprocess_, &scan_flags_, &scan_gather_,
                     &scan_single_, &scan_compact_, &scan_emit_, &radix_hist_, &radix_scatter_,
                     &ranges_, &raster_})
    if (p->id) gl_.DeleteProgram(p->id);
  ctx_->Release();
}

Result<Program> GlRenderer::Impl::Build(const std::string& name, const std::string& defines,
                                        std::initializer_list<std::string_view> parts,
                                        bool subgroups) {
  std::string source = "#version 450\n";
  if (subgroups)
    source += "#extension GL_KHR_shader_subgroup_basic : require\n"
              "#extension GL_KHR_shader_subgroup_arithmetic : require\n#define SUBGROUP_SCAN\n";
  source += "#define TILE " + std::to_string(render::kTileSize) + "\n#define BTILE " +
            std::to_string(blend_tile_) + "\n" + defines + std::string(shaders::kShaderCommon);
  for (std::string_view p : parts) source += p;
  const GLuint shader = gl_.CreateShader(GL_COMPUTE_SHADER);
  const char* text = source.c_str();
  gl_.ShaderSource(shader, 1, &text, nullptr);
  gl_.CompileShader(shader);
  GLint ok = 0;
  gl_.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  auto info = [&](GLuint obj, bool is_program) {
    GLint len = 0;
    if (is_program) gl_.GetProgramiv(obj, GL_INFO_LOG_LENGTH, &len);
    else gl_.GetShaderiv(obj, GL_INFO_LOG_LENGTH, &len);
    std::string log(size_t(std::max(len, 1)), '\0');
    if (is_program) gl_.GetProgramInfoLog(obj, len, nullptr, log.data());
    else gl_.GetShaderInfoLog(obj, len, nullptr, log.data());
    return log;
  };
  if (!ok) {
    const std::string log = info(shader, false);
    gl_.DeleteShader(shader);
    return Unexpected(ErrorCode::kInternal, "render_gl: shader " + name + " does not compile on " +
                                                ctx_->description() + ": " + log);
  }
  Program p;
  p.name = name;
  p.id = gl_.CreateProgram();
  gl_.AttachShader(p.id, shader);
  gl_.LinkProgram(p.id);
  gl_.DeleteShader(shader);
  gl_.GetProgramiv(p.id, GL_LINK_STATUS, &ok);
  if (!ok) {
    const std::string log = info(p.id, true);
    gl_.DeleteProgram(p.id);
    return Unexpected(ErrorCode::kInternal, "render_gl: shader " + name + " does not link: " + log);
  }
  return p;
}

GLint GlRenderer::Impl::Loc(Program& p, std::string_view name) {
  auto it = p.locations.find(name);
  if (it != p.locations.end()) return it->second;
  const GLint loc = gl_.GetUniformLocation(p.id, std::string(name).c_str());
  p.locations.emplace(name, loc);  // names are string literals, so the view stays valid
  return loc;
}

Status GlRenderer::Impl::Init() {
  using namespace shaders;
  const std::string_view scan = kShaderGroupScan;
  SPLATCAST_ASSIGN_OR_RETURN(bind_faces_, Build("bind_faces", "", {kShaderBindFaces}));
  SPLATCAST_ASSIGN_OR_RETURN(bind_gaussians_, Build("bind_gaussians", "", {kShaderBindGaussians}));
  SPLATCAST_ASSIGN_OR_RETURN(preprocess_, Build("preprocess", "", {kShaderPreprocess}));
  SPLATCAST_ASSIGN_OR_RETURN(scan_flags_, Build("scan/flags", "#define SCAN_BLOCKS\n#define INPUT_FLAGS\n", {scan, kShaderScan}));
  SPLATCAST_ASSIGN_OR_RETURN(scan_gather_, Build("scan/gather", "#define SCAN_BLOCKS\n", {scan, kShaderScan}));
  SPLATCAST_ASSIGN_OR_RETURN(scan_single_, Build("scan/single", "#define SCAN_SINGLE\n", {scan, kShaderScan}));
  SPLATCAST_ASSIGN_OR_RETURN(scan_compact_, Build("scan/compact", "#define SCAN_COMPACT\n", {scan, kShaderScan}));
  SPLATCAST_ASSIGN_OR_RETURN(scan_emit_, Build("scan/emit", "#define SCAN_EMIT\n", {scan, kShaderScan}));
  SPLATCAST_ASSIGN_OR_RETURN(radix_hist_, Build("radix/hist", "#define RADIX_HIST\n", {scan, kShaderRadix}));
  SPLATCAST_ASSIGN_OR_RETURN(radix_scatter_, Build("radix/scatter", "#define RADIX_SCATTER\n", {scan, kShaderRadix}));
  SPLATCAST_ASSIGN_OR_RETURN(ranges_, Build("ranges", "", {kShaderRanges}));
  SPLATCAST_ASSIGN_OR_RETURN(raster_, Build("raster", "", {kShaderRaster}));
  gl_.CreateQueries(GL_TIMESTAMP, 4, queries_);
  GLint block = 0;  // GetIntegerv clamps larger limits (2 GiB on NVIDIA) to INT_MAX
  gl_.GetIntegerv(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &block);
  max_block_bytes_ = size_t(std::max(block, 1 << 24));
  Ensure(counts_, kCountsBytes, true);
  if (GLenum e = gl_.GetError(); e != GL_NO_ERROR)
    return Unexpected(ErrorCode::kInternal, "render_gl: GL error " + std::to_string(e) + " at start-up");
  sort_path_ = "plain compute sort";
  if (allow_subgroups_) {
    const std::string why = TrySubgroups();
    sort_path_ = why.empty() ? "subgroup sort" : "plain compute sort: " + why;
  }
  return Ok();
}

void GlRenderer::Impl::Ensure(Buffer& b, size_t bytes, bool exact) {
  bytes = std::max<size_t>(bytes, 64);
  if (b.bytes >= bytes) return;
  if (b.id) gl_.DeleteBuffers(1, &b.id);
  if (!exact) bytes += bytes / 4;  // headroom so that slowly growing inputs do not reallocate
  gl_.CreateBuffers(1, &b.id);
  gl_.NamedBufferStorage(b.id, GLsizeiptr(bytes), nullptr, GL_DYNAMIC_STORAGE_BIT);
  b.bytes = bytes;
}

Status GlRenderer::Impl::ValidateFrame(const scene::Camera& camera,
                                       const render::RenderOptions& options,
                                       const render::RenderTarget& target) {
  SPLATCAST_RETURN_IF_ERROR(render::ValidateImageSize(camera.width, camera.height));
  SPLATCAST_RETURN_IF_ERROR(camera.Validate());
  if (!target.frame && !target.image)
    return Unexpected(ErrorCode::kInvalidArgument, "render: no frame buffer or image to write");
  if (target.image && target.image->channels != 3 && target.image->channels != 4)
    return Unexpected(ErrorCode::kInvalidArgument, "render: image must have 3 or 4 channels, got " +
                                                       std::to_string(target.image->channels));
  if (!options.background.allFinite() || !std::isfinite(options.scale_modifier))
    return Unexpected(ErrorCode::kInvalidArgument, "render: background or scale modifier not finite");
  return ctx_->MakeCurrent();
}

void GlRenderer::Impl::SetCamera(const scene::Camera& cam, const render::RenderOptions& options,
                                 const render::RenderTarget& target, FrameParams* p) {
  const Eigen::Vector3f campos = cam.Position();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p->w[r * 3 + c] = cam.rotation(r, c);
    p->t[r] = cam.translation[r];
    p->campos[r] = campos[r];
    p->background[r] = options.background[r];
  }
  p->fx = cam.fx;
  p->fy = cam.fy;
  p->ox = cam.cx - 0.5f;  // the reference's integer-pixel convention
  p->oy = cam.cy - 0.5f;
  p->lim_x = 1.3f * cam.TanHalfFovX();
  p->lim_y = 1.3f * cam.TanHalfFovY();
  p->width = cam.width;
  p->height = cam.height;
  p->tiles_x = (cam.width + render::kTileSize - 1) / render::kTileSize;
  p->tiles_y = (cam.height + render::kTileSize - 1) / render::kTileSize;
  p->btiles_x = (cam.width + blend_tile_ - 1) / blend_tile_;
  p->btiles_y = (cam.height + blend_tile_ - 1) / blend_tile_;
  p->modifier = options.scale_modifier;
  p->outputs = (target.image ? 1 : 0) | (target.frame ? 2 : 0);
  target_ = target;
}

void GlRenderer::Impl::EnsureFrameBuffers() {
  const size_t n = std::max<size_t>(frame_.n, 1);
  Ensure(splats_, n * 64);
  Ensure(depth_, n * 4);
  Ensure(touched_, n * 4);
  Ensure(prefix_, n * 4);
  Ensure(sums_, size_t(Groups(n, kBlock)) * 4);
  for (int i = 0; i < 2; ++i) {
    Ensure(keys_[i], n * 4);
    Ensure(vals_[i], n * 4);
  }
  // A first guess of the pair count (small splats touch 2-4 tiles of 16, 4-9 of 8); the
  // read-back corrects it.
  const size_t guess = (blend_tile_ == 8 ? 8 : 4) * n;
  if (pair_cap_ < guess) pair_cap_ = uint32_t(std::min<size_t>(guess + 4096, 0x7fffffffu));
  for (int i = 0; i < 2; ++i) {
    Ensure(pair_keys_[i], size_t(pair_cap_) * 4, true);
    Ensure(pair_vals_[i], size_t(pair_cap_) * 4, true);
  }
  Ensure(hist_, size_t(Groups(std::max<size_t>(n, pair_cap_), kBlock)) * (1u << kRadixBits) * 4);
  const size_t pixels = size_t(frame_.width) * size_t(frame_.height);
  Ensure(ranges_buf_, size_t(frame_.btiles_x) * size_t(frame_.btiles_y) * 8, true);
  Ensure(out8_, (frame_.outputs & 1) ? pixels * 4 : 64, true);
  Ensure(outf_, (frame_.outputs & 2) ? pixels * 16 : 64, true);
  const size_t need = kCountsBytes + pixels * 4 + pixels * 16;
  if (readback_.bytes < need) {
    if (mapped_) gl_.UnmapNamedBuffer(readback_.id);
    if (readback_.id) gl_.DeleteBuffers(1, &readback_.id);
    gl_.CreateBuffers(1, &readback_.id);
    const GLbitfield flags = GL_MAP_READ_BIT | GL_MAP_PERSISTENT_BIT | GL_MAP_COHERENT_BIT;
    gl_.NamedBufferStorage(readback_.id, GLsizeiptr(need), nullptr, flags | GL_CLIENT_STORAGE_BIT);
    mapped_ = static_cast<const uint8_t*>(gl_.MapNamedBufferRange(readback_.id, 0, GLsizeiptr(need), flags));
    readback_.bytes = need;
  }
}

void GlRenderer::Impl::RadixSort(Buffer* keys, Buffer* vals, int slot, uint32_t cap, int bits,
                                 int* src) {
  const uint32_t groups = Groups(cap, kBlock);
  for (int shift = 0; shift < bits; shift += kRadixBits) {
    const int s = *src, d = 1 - s;
    Use(radix_hist_);
    Uniform(radix_hist_, "u_shift", GLuint(shift));
    UniformI(radix_hist_, "u_count_slot", slot);
    Uniform(radix_hist_, "u_cap", cap);
    Bind(0, keys[s]);
    Bind(4, hist_);
    Bind(5, counts_);
    Dispatch(groups);
    Use(scan_single_);
    Uniform(scan_single_, "u_n", 0);
    UniformI(scan_single_, "u_count_slot", slot);
    Uniform(scan_single_, "u_cap", cap);
    Uniform(scan_single_, "u_block", kBlock);
    Uniform(scan_single_, "u_mult", 1u << kRadixBits);
    UniformI(scan_single_, "u_total_slot", -1);
    Bind(3, hist_);
    Dispatch(1);
    Use(radix_scatter_);
    Uniform(radix_scatter_, "u_shift", GLuint(shift));
    UniformI(radix_scatter_, "u_count_slot", slot);
    Uniform(radix_scatter_, "u_cap", cap);
    Bind(0, keys[s]);
    Bind(1, vals[s]);
    Bind(2, keys[d]);
    Bind(3, vals[d]);
    Bind(4, hist_);
    Dispatch(groups);
    *src = d;
  }
}

void GlRenderer::Impl::RunFrame() {
  const FrameParams& f = frame_;
  const uint32_t n = f.n;
  const GLuint zero = 0;
  gl_.ClearNamedBufferSubData(counts_.id, GL_R32UI, 0, kCountsBytes, GL_RED_INTEGER,
                              GL_UNSIGNED_INT, &zero);
  gl_.QueryCounter(queries_[0], GL_TIMESTAMP);
  const Buffer& geom = f.avatar ? av_world_ : geom_;
  const Buffer& attr = f.avatar ? av_attr_ : attr_;
  if (f.avatar && n > 0) {
    Use(bind_faces_);
    Uniform(bind_faces_, "u_faces", av_faces_count_);
    Bind(0, av_verts_);
    Bind(1, av_faces_);
    Bind(2, av_frames_);
    Dispatch(Groups(av_faces_count_, kLocal));
    Use(bind_gaussians_);
    Uniform(bind_gaussians_, "u_n", n);
    Bind(0, av_local_);
    Bind(1, av_binding_);
    Bind(2, av_frames_);
    Bind(3, av_world_);
    Dispatch(Groups(n, kLocal));
  }
  if (n > 0) {
    Program& p = preprocess_;
    Use(p);
    Uniform(p, "u_n", n);
    UniformI(p, "u_sh_degree", f.sh_degree);
    gl_.ProgramUniform1fv(p.id, Loc(p, "u_w"), 9, f.w);
    gl_.ProgramUniform3f(p.id, Loc(p, "u_t"), f.t[0], f.t[1], f.t[2]);
    gl_.ProgramUniform3f(p.id, Loc(p, "u_campos"), f.campos[0], f.campos[1], f.campos[2]);
    gl_.ProgramUniform2f(p.id, Loc(p, "u_focal"), f.fx, f.fy);
    gl_.ProgramUniform2f(p.id, Loc(p, "u_offset"), f.ox, f.oy);
    gl_.ProgramUniform2f(p.id, Loc(p, "u_lim"), f.lim_x, f.lim_y);
    gl_.ProgramUniform2f(p.id, Loc(p, "u_grid"), float(f.tiles_x), float(f.tiles_y));
    gl_.ProgramUniform2i(p.id, Loc(p, "u_size"), f.width, f.height);
    gl_.ProgramUniform1f(p.id, Loc(p, "u_modifier"), f.modifier);
    Bind(0, geom);
    Bind(1, attr);
    Bind(2, splats_);
    Bind(3, depth_);
    Bind(4, touched_);
    Bind(5, counts_);
    Dispatch(Groups(n, kLocal));
    // Visible Gaussians, in index order, with their depth keys.
    Use(scan_flags_);
    Uniform(scan_flags_, "u_n", n);
    UniformI(scan_flags_, "u_count_slot", -1);
    Uniform(scan_flags_, "u_cap", n);
    Bind(0, touched_);
    Bind(1, touched_);
    Bind(2, prefix_);
    Bind(3, sums_);
    Dispatch(Groups(n, kBlock));
    Use(scan_single_);
    Uniform(scan_single_, "u_n", n);
    UniformI(scan_single_, "u_count_slot", -1);
    Uniform(scan_single_, "u_cap", n);
    Uniform(scan_single_, "u_block", kBlock);
    Uniform(scan_single_, "u_mult", 1);
    UniformI(scan_single_, "u_total_slot", kVisible);
    Dispatch(1);
    Use(scan_compact_);
    Uniform(scan_compact_, "u_n", n);
    UniformI(scan_compact_, "u_count_slot", -1);
    Uniform(scan_compact_, "u_cap", n);
    Bind(6, depth_);
    Bind(7, keys_[0]);
    Bind(8, vals_[0]);
    Dispatch(Groups(n, kLocal));
  }
  gl_.QueryCounter(queries_[1], GL_TIMESTAMP);
  final_pairs_ = 0;
  if (n > 0) {
    int src = 0;
    RadixSort(keys_, vals_, kVisible, n, 32, &src);  // 8 passes: ends in buffer 0
    // Pairs, in depth order: scan the tiles touched, then emit.
    Use(scan_gather_);
    Uniform(scan_gather_, "u_n", 0);
    UniformI(scan_gather_, "u_count_slot", kVisible);
    Uniform(scan_gather_, "u_cap", n);
    Bind(0, touched_);
    Bind(1, vals_[src]);
    Bind(2, prefix_);
    Bind(3, sums_);
    Bind(5, counts_);
    Dispatch(Groups(n, kBlock));
    Use(scan_single_);
    Uniform(scan_single_, "u_n", 0);
    UniformI(scan_single_, "u_count_slot", kVisible);
    Uniform(scan_single_, "u_cap", n);
    Uniform(scan_single_, "u_block", kBlock);
    Uniform(scan_single_, "u_mult", 1);
    UniformI(scan_single_, "u_total_slot", kPairs);
    Dispatch(1);
    Use(scan_emit_);
    Uniform(scan_emit_, "u_n", 0);
    UniformI(scan_emit_, "u_count_slot", kVisible);
    Uniform(scan_emit_, "u_cap", n);
    Uniform(scan_emit_, "u_tiles_x", GLuint(f.btiles_x));
    Uniform(scan_emit_, "u_tiles", GLuint(f.btiles_x * f.btiles_y));
    Uniform(scan_emit_, "u_pair_cap", pair_cap_);
    Bind(1, vals_[src]);
    Bind(4, splats_);
    Bind(7, pair_keys_[0]);
    Bind(8, pair_vals_[0]);
    Dispatch(Groups(n, kLocal));
    const int tiles = f.btiles_x * f.btiles_y;
    const int bits = std::max(1, int(std::bit_width(unsigned(tiles))));  // ids 0..tiles (sentinel)
    int psrc = 0;
    RadixSort(pair_keys_, pair_vals_, kPairs, pair_cap_, bits, &psrc);
    final_pairs_ = psrc;
  }
  gl_.QueryCounter(queries_[2], GL_TIMESTAMP);
  const GLuint zeros = 0;
  gl_.ClearNamedBufferSubData(ranges_buf_.id, GL_R32UI, 0,
                              GLsizeiptr(size_t(f.btiles_x) * size_t(f.btiles_y) * 8), GL_RED_INTEGER,
                              GL_UNSIGNED_INT, &zeros);
  if (n > 0) {
    Use(ranges_);
    Uniform(ranges_, "u_pair_cap", pair_cap_);
    Uniform(ranges_, "u_tiles", GLuint(f.btiles_x * f.btiles_y));
    Bind(0, pair_keys_[final_pairs_]);
    Bind(1, ranges_buf_);
    Bind(5, counts_);
    Dispatch(Groups(pair_cap_, kLocal));
  }
  Program& r = raster_;
  Use(r);
  gl_.ProgramUniform2i(r.id, Loc(r, "u_size"), f.width, f.height);
  Uniform(r, "u_tiles_x", GLuint(f.btiles_x));
  gl_.ProgramUniform3f(r.id, Loc(r, "u_background"), f.background[0], f.background[1], f.background[2]);
  UniformI(r, "u_outputs", f.outputs);
  Bind(0, ranges_buf_);
  Bind(1, pair_vals_[final_pairs_]);
  Bind(2, splats_);
  Bind(3, out8_);
  Bind(4, outf_);
  Bind(5, counts_);
  Dispatch(GLuint(f.btiles_x), GLuint(f.btiles_y));
  gl_.QueryCounter(queries_[3], GL_TIMESTAMP);
  // Into the mapped read-back buffer; the fence tells Collect when it has landed.
  gl_.MemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT | GL_CLIENT_MAPPED_BUFFER_BARRIER_BIT);
  const size_t pixels = size_t(f.width) * size_t(f.height);
  gl_.CopyNamedBufferSubData(counts_.id, readback_.id, 0, 0, kCountsBytes);
  if (f.outputs & 1)
    gl_.CopyNamedBufferSubData(out8_.id, readback_.id, 0, GLintptr(kCountsBytes), GLsizeiptr(pixels * 4));
  if (f.outputs & 2)
    gl_.CopyNamedBufferSubData(outf_.id, readback_.id, 0, GLintptr(kCountsBytes + pixels * 4),
                               GLsizeiptr(pixels * 16));
  if (fence_) gl_.DeleteSync(fence_);
  fence_ = gl_.FenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  gl_.Flush();
}

Status GlRenderer::Impl::SubmitCloud(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                                     const render::RenderOptions& options,
                                     const render::RenderTarget& target) {
  if (fence_) SPLATCAST_RETURN_IF_ERROR(Collect(nullptr));
  SPLATCAST_RETURN_IF_ERROR(ValidateFrame(camera, options, target));
  SPLATCAST_RETURN_IF_ERROR(cloud.Validate());
  SPLATCAST_RETURN_IF_ERROR(CheckSize(cloud.size(), cloud.ShCount()));
  submitted_ = Clock::now();
  frame_ = FrameParams{};
  frame_.n = uint32_t(cloud.size());
  frame_.sh_degree = cloud.sh_degree;
  SetCamera(camera, options, target, &frame_);
  const size_t n = cloud.size();
  const size_t planes_attr = 1 + size_t(cloud.ShCount()) * 3;
  Ensure(geom_, n * 10 * 4);
  Ensure(attr_, n * planes_attr * 4);
  const std::vector<float>* geom[10] = {&cloud.pos_x,   &cloud.pos_y,   &cloud.pos_z, &cloud.scale_x,
                                        &cloud.scale_y, &cloud.scale_z, &cloud.rot_w, &cloud.rot_x,
                                        &cloud.rot_y,   &cloud.rot_z};
  if (n > 0) {
    for (int k = 0; k < 10; ++k)
      gl_.NamedBufferSubData(geom_.id, GLintptr(size_t(k) * n * 4), GLsizeiptr(n * 4), geom[k]->data());
    gl_.NamedBufferSubData(attr_.id, 0, GLsizeiptr(n * 4), cloud.opacity.data());
    gl_.NamedBufferSubData(attr_.id, GLintptr(n * 4), GLsizeiptr(cloud.sh.size() * 4), cloud.sh.data());
  }
  EnsureFrameBuffers();
  RunFrame();
  return Ok();
}

Status GlRenderer::Impl::SetAvatar(const avatar::Avatar& av, std::span<const int32_t> faces,
                                   int num_vertices) {
  if (fence_) SPLATCAST_RETURN_IF_ERROR(Collect(nullptr));
  if (!av.bound())
    return Unexpected(ErrorCode::kInvalidArgument, "render_gl: SetAvatar needs a mesh-bound avatar");
  SPLATCAST_RETURN_IF_ERROR(CheckSize(av.size(), av.cloud().ShCount()));
  if (faces.size() != size_t(av.num_faces()) * 3)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render_gl: mesh has " + std::to_string(faces.size() / 3) +
                          " faces, the avatar's bindings expect " + std::to_string(av.num_faces()));
  if (num_vertices <= 0)
    return Unexpected(ErrorCode::kInvalidArgument, "render_gl: vertex count must be positive");
  for (int32_t f : faces)
    if (f < 0 || f >= num_vertices)
      return Unexpected(ErrorCode::kInvalidArgument, "render_gl: face index " + std::to_string(f) +
                                                         " outside [0, " + std::to_string(num_vertices) + ")");
  SPLATCAST_RETURN_IF_ERROR(ctx_->MakeCurrent());
  const scene::GaussianCloud& cloud = av.cloud();
  const size_t n = av.size();
  const auto local = av.local();
  Ensure(av_local_, n * 10 * 4, true);
  Ensure(av_world_, n * 10 * 4, true);
  const std::span<const float> planes[10] = {local.x,  local.y,  local.z,  local.sx, local.sy,
                                             local.sz, local.qw, local.qx, local.qy, local.qz};
  for (int k = 0; k < 10; ++k)
    gl_.NamedBufferSubData(av_local_.id, GLintptr(size_t(k) * n * 4), GLsizeiptr(n * 4), planes[k].data());
  Ensure(av_attr_, n * (1 + size_t(cloud.ShCount()) * 3) * 4, true);
  gl_.NamedBufferSubData(av_attr_.id, 0, GLsizeiptr(n * 4), cloud.opacity.data());
  gl_.NamedBufferSubData(av_attr_.id, GLintptr(n * 4), GLsizeiptr(cloud.sh.size() * 4), cloud.sh.data());
  Ensure(av_binding_, n * 4, true);
  gl_.NamedBufferSubData(av_binding_.id, 0, GLsizeiptr(n * 4), av.binding().data());
  Ensure(av_faces_, faces.size() * 4, true);
  gl_.NamedBufferSubData(av_faces_.id, 0, GLsizeiptr(faces.size() * 4), faces.data());
  Ensure(av_verts_, size_t(num_vertices) * 12, true);
  Ensure(av_frames_, size_t(av.num_faces()) * 17 * 4, true);
  av_n_ = uint32_t(n);
  av_faces_count_ = uint32_t(av.num_faces());
  av_vertices_ = uint32_t(num_vertices);
  av_sh_degree_ = cloud.sh_degree;
  has_avatar_ = true;
  return Ok();
}

Status GlRenderer::Impl::SubmitAvatar(std::span<const float> vertices, const scene::Camera& camera,
                                      const render::RenderOptions& options,
                                      const render::RenderTarget& target) {
  if (fence_) SPLATCAST_RETURN_IF_ERROR(Collect(nullptr));
  if (!has_avatar_)
    return Unexpected(ErrorCode::kInvalidArgument, "render_gl: RenderAvatar before SetAvatar");
  if (vertices.size() != size_t(av_vertices_) * 3)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render_gl: " + std::to_string(vertices.size()) + " vertex floats, expected " +
                          std::to_string(size_t(av_vertices_) * 3));
  for (float v : vertices)
    if (!std::isfinite(v))
      return Unexpected(ErrorCode::kInvalidArgument, "render_gl: posed vertices contain NaN or Inf");
  SPLATCAST_RETURN_IF_ERROR(ValidateFrame(camera, options, target));
  submitted_ = Clock::now();
  frame_ = FrameParams{};
  frame_.n = av_n_;
  frame_.sh_degree = av_sh_degree_;
  frame_.avatar = true;
  SetCamera(camera, options, target, &frame_);
  gl_.NamedBufferSubData(av_verts_.id, 0, GLsizeiptr(vertices.size() * 4), vertices.data());
  EnsureFrameBuffers();
  RunFrame();
  return Ok();
}

bool GlRenderer::Impl::SortMatchesStableSort() {
  // 40k keys with many duplicates (so that stability shows) through the full 32-bit sort.
  const uint32_t n = 40000;
  std::vector<uint32_t> keys(n), vals(n);
  uint32_t x = 12345;
  for (uint32_t i = 0; i < n; ++i) {
    x = x * 1664525u + 1013904223u;
    keys[i] = (x >> 3) & 0xf00f00ffu;
    vals[i] = i;
  }
  frame_ = FrameParams{};
  frame_.n = n;
  frame_.width = frame_.height = 16;
  frame_.tiles_x = frame_.tiles_y = 1;
  frame_.btiles_x = frame_.btiles_y = 2;
  EnsureFrameBuffers();
  gl_.NamedBufferSubData(keys_[0].id, 0, n * 4, keys.data());
  gl_.NamedBufferSubData(vals_[0].id, 0, n * 4, vals.data());
  const uint32_t counts[kSlots] = {n, 0, 0, 0, 0, 0, 0, 0};
  gl_.NamedBufferSubData(counts_.id, 0, kCountsBytes, counts);
  int src = 0;
  RadixSort(keys_, vals_, kVisible, n, 32, &src);
  std::vector<uint32_t> got_keys(n), got_vals(n);
  gl_.GetNamedBufferSubData(keys_[src].id, 0, n * 4, got_keys.data());
  gl_.GetNamedBufferSubData(vals_[src].id, 0, n * 4, got_vals.data());
  frame_ = FrameParams{};
  std::vector<uint32_t> order(n);
  for (uint32_t i = 0; i < n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return keys[a] < keys[b]; });
  bool same = gl_.GetError() == GL_NO_ERROR;
  for (uint32_t i = 0; same && i < n; ++i) same = got_vals[i] == order[i] && got_keys[i] == keys[order[i]];
  return same;
}

std::string GlRenderer::Impl::TrySubgroups() {
  if (!ctx_->HasExtension("GL_KHR_shader_subgroup")) return "no GL_KHR_shader_subgroup";
  GLint stages = 0, features = 0, size = 0;
  gl_.GetIntegerv(GL_SUBGROUP_SUPPORTED_STAGES_KHR, &stages);
  gl_.GetIntegerv(GL_SUBGROUP_SUPPORTED_FEATURES_KHR, &features);
  gl_.GetIntegerv(GL_SUBGROUP_SIZE_KHR, &size);
  if (!(stages & GL_COMPUTE_SHADER_BIT) || !(features & GL_SUBGROUP_FEATURE_ARITHMETIC_BIT_KHR) ||
      size < 16)
    return "subgroups without compute arithmetic or smaller than 16 (size " + std::to_string(size) + ")";
  using namespace shaders;
  auto single = Build("scan/single+subgroup", "#define SCAN_SINGLE\n", {kShaderGroupScan, kShaderScan}, true);
  if (!single) return single.error().message;
  auto scatter = Build("radix/scatter+subgroup", "#define RADIX_SCATTER\n", {kShaderGroupScan, kShaderRadix}, true);
  if (!scatter) {
    gl_.DeleteProgram(single->id);
    return scatter.error().message;
  }
  std::swap(scan_single_, *single);
  std::swap(radix_scatter_, *scatter);
  const bool same = SortMatchesStableSort();
  if (!same) {
    std::swap(scan_single_, *single);
    std::swap(radix_scatter_, *scatter);
  }
  gl_.DeleteProgram(single->id);
  gl_.DeleteProgram(scatter->id);
  if (!same) return "the subgroup sort disagreed with std::stable_sort; using the plain path";
  subgroups_ = true;
  return "";
}

Status GlRenderer::Impl::CheckSize(size_t n, int sh_coefficients) const {
  const size_t attr = (1 + size_t(sh_coefficients) * 3) * n * 4;
  const size_t largest = std::max({attr, n * 64, size_t(pair_cap_) * 4});
  if (largest > max_block_bytes_ || (1 + size_t(sh_coefficients) * 3) * n >= (size_t(1) << 32))
    return Unexpected(ErrorCode::kUnavailable,
                      "render_gl: " + std::to_string(n) + " Gaussians need a " +
                          std::to_string(largest >> 20) + " MiB storage buffer; " +
                          ctx_->description() + " allows " + std::to_string(max_block_bytes_ >> 20) +
                          " MiB");
  return Ok();
}

Status GlRenderer::Impl::WaitFence() {
  for (int tries = 0; tries < 600; ++tries) {  // 60 s: a lost GPU, not a slow frame
    const GLenum r = gl_.ClientWaitSync(fence_, GL_SYNC_FLUSH_COMMANDS_BIT, 100'000'000);
    if (r == GL_ALREADY_SIGNALED || r == GL_CONDITION_SATISFIED) return Ok();
    if (r == GL_WAIT_FAILED) return Unexpected(ErrorCode::kInternal, "render_gl: glClientWaitSync failed");
  }
  return Unexpected(ErrorCode::kInternal, "render_gl: frame not finished after 60 s");
}

Status GlRenderer::Impl::Collect(render::RenderStats* stats) {
  if (!fence_) return Unexpected(ErrorCode::kInvalidArgument, "render_gl: Collect without a submitted frame");
  SPLATCAST_RETURN_IF_ERROR(ctx_->MakeCurrent());
  auto done = [&] {
    gl_.DeleteSync(fence_);
    fence_ = nullptr;
  };
  if (auto st = WaitFence(); !st) {
    done();
    return st;
  }
  uint32_t counts[kSlots];
  std::memcpy(counts, mapped_, kCountsBytes);
  if (size_t(counts[kPairs]) * 4 > max_block_bytes_) {
    done();
    return Unexpected(ErrorCode::kUnavailable,
                      "render_gl: " + std::to_string(counts[kPairs]) +
                          " (tile, Gaussian) pairs exceed one storage buffer of " +
                          std::to_string(max_block_bytes_ >> 20) + " MiB");
  }
  if (counts[kPairs] > pair_cap_) {
    // More pairs than room: grow and run the frame again from the resident inputs.
    SPLATCAST_LOG_DEBUG("render_gl", "pair buffers grow from {} to {}", pair_cap_, counts[kPairs]);
    pair_cap_ = uint32_t(std::min<uint64_t>(uint64_t(counts[kPairs]) * 5 / 4 + 4096, 0x7fffffffu));
    EnsureFrameBuffers();
    RunFrame();
    if (auto st = WaitFence(); !st) {
      done();
      return st;
    }
    std::memcpy(counts, mapped_, kCountsBytes);
  }
  done();
  if (GLenum e = gl_.GetError(); e != GL_NO_ERROR)
    return Unexpected(ErrorCode::kInternal, "render_gl: GL error " + std::to_string(e) + " in the frame");
  const size_t pixels = size_t(frame_.width) * size_t(frame_.height);
  if (target_.image) {
    core::Image& img = *target_.image;
    img.Resize(frame_.width, frame_.height, img.channels);
    const uint8_t* src = mapped_ + kCountsBytes;
    if (img.channels == 4) {
      std::memcpy(img.pixels.data(), src, pixels * 4);
    } else {
      uint8_t* dst = img.pixels.data();
      for (size_t p = 0; p < pixels; ++p) {
        dst[p * 3] = src[p * 4];
        dst[p * 3 + 1] = src[p * 4 + 1];
        dst[p * 3 + 2] = src[p * 4 + 2];
      }
    }
  }
  if (target_.frame) {
    render::FrameBuffer& fb = *target_.frame;
    fb.Resize(frame_.width, frame_.height);
    const auto* src = reinterpret_cast<const float*>(mapped_ + kCountsBytes + pixels * 4);
    for (size_t p = 0; p < pixels; ++p) {
      fb.color[p * 3] = src[p * 4];
      fb.color[p * 3 + 1] = src[p * 4 + 1];
      fb.color[p * 3 + 2] = src[p * 4 + 2];
      fb.transmittance[p] = src[p * 4 + 3];
    }
  }
  if (stats) {
    GLuint64 ts[4] = {0, 0, 0, 0};
    for (int i = 0; i < 4; ++i) gl_.GetQueryObjectui64v(queries_[i], GL_QUERY_RESULT, &ts[i]);
    *stats = render::RenderStats{};
    stats->preprocess_ms = double(ts[1] - ts[0]) * 1e-6;
    stats->sort_ms = double(ts[2] - ts[1]) * 1e-6;
    stats->blend_ms = double(ts[3] - ts[2]) * 1e-6;
    stats->total_ms = Ms(submitted_, Clock::now());
    stats->gaussians = frame_.n;
    stats->dropped_non_finite = counts[kNonFinite];
    stats->visible = counts[kVisible];
    stats->pairs = counts[kPairs];
    stats->evaluations = counts[kEvaluations];
  }
  return Ok();
}

namespace {
bool IsSoftwareContext(const GlContext& c) {
  if (c.platform() == "osmesa") return true;
  for (const char* soft : {"llvmpipe", "softpipe", "swrast", "SwiftShader"})
    if (c.renderer().find(soft) != std::string::npos) return true;
  return false;
}

// Releases the context at the end of a call unless the renderer stays current.
class CallScope {
 public:
  CallScope(GlContext& ctx, bool stay_current) : ctx_(ctx), stay_(stay_current) {}
  ~CallScope() {
    if (!stay_) ctx_.Release();
  }
  CallScope(const CallScope&) = delete;
  CallScope& operator=(const CallScope&) = delete;

 private:
  GlContext& ctx_;
  bool stay_;
};
}  // namespace

GlRenderer::GlRenderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {
  name_ = "gl-" + impl_->context().platform() + " (" + impl_->context().renderer() + ")";
}
// Impl's destructor makes the context current to free the GL objects, then it is destroyed.
GlRenderer::~GlRenderer() = default;

Result<std::unique_ptr<GlRenderer>> GlRenderer::Create(const GlRendererOptions& options) {
  if (options.blend_tile != 8 && options.blend_tile != 16)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render_gl: blend_tile must be 8 or 16, got " + std::to_string(options.blend_tile));
  SPLATCAST_ASSIGN_OR_RETURN(auto ctx, CreateContext({.platform = options.platform, .device = options.device}));
  if (options.hardware_only && IsSoftwareContext(*ctx))
    return Unexpected(ErrorCode::kUnavailable,
                      "render_gl: the only OpenGL is a software rasterizer (" + ctx->description() +
                          "), slower than the CPU renderer");
  auto impl = std::make_unique<Impl>(std::move(ctx), options.allow_subgroups, options.blend_tile);
  SPLATCAST_RETURN_IF_ERROR(impl->Init());
  impl->context().Release();  // the first call makes it current on the rendering thread
  SPLATCAST_LOG_INFO("render_gl", "GL renderer on {} ({})", impl->context().description(),
                     impl->sort_path());
  std::unique_ptr<GlRenderer> r(new GlRenderer(std::move(impl)));
  r->stay_current_ = options.stay_current;
  return r;
}

Status GlRenderer::Render(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                          const render::RenderOptions& options, const render::RenderTarget& target) {
  CallScope scope(impl_->context(), stay_current_);
  SPLATCAST_RETURN_IF_ERROR(impl_->SubmitCloud(cloud, camera, options, target));
  return impl_->Collect(&stats_);
}

Status GlRenderer::SetAvatar(const avatar::Avatar& avatar, std::span<const int32_t> faces,
                             int num_vertices) {
  CallScope scope(impl_->context(), stay_current_);
  return impl_->SetAvatar(avatar, faces, num_vertices);
}

Status GlRenderer::RenderAvatar(std::span<const float> vertices, const scene::Camera& camera,
                                const render::RenderOptions& options,
                                const render::RenderTarget& target) {
  CallScope scope(impl_->context(), stay_current_);
  SPLATCAST_RETURN_IF_ERROR(impl_->SubmitAvatar(vertices, camera, options, target));
  return impl_->Collect(&stats_);
}

Status GlRenderer::SubmitCloud(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                               const render::RenderOptions& options,
                               const render::RenderTarget& target) {
  CallScope scope(impl_->context(), stay_current_);
  return impl_->SubmitCloud(cloud, camera, options, target);
}
Status GlRenderer::SubmitAvatar(std::span<const float> vertices, const scene::Camera& camera,
                                const render::RenderOptions& options,
                                const render::RenderTarget& target) {
  CallScope scope(impl_->context(), stay_current_);
  return impl_->SubmitAvatar(vertices, camera, options, target);
}
Status GlRenderer::Collect() {
  CallScope scope(impl_->context(), stay_current_);
  return impl_->Collect(&stats_);
}

bool GlRenderer::UsesSubgroups() const { return impl_->subgroups(); }

bool GlRenderer::IsSoftware() const { return IsSoftwareContext(impl_->context()); }

Status GlRenderer::VerifySort() {
  CallScope scope(impl_->context(), stay_current_);
  SPLATCAST_RETURN_IF_ERROR(impl_->context().MakeCurrent());
  if (impl_->busy())
    return Unexpected(ErrorCode::kInvalidArgument, "render_gl: VerifySort with a frame in flight");
  if (!impl_->SortMatchesStableSort())
    return Unexpected(ErrorCode::kInternal, "render_gl: the GPU radix sort disagrees with std::stable_sort");
  return Ok();
}

int64_t GlRenderer::MaxGaussians(int sh_degree) const { return impl_->MaxGaussians(sh_degree); }

const std::string& GlRenderer::platform() const { return impl_->context().platform(); }
const std::string& GlRenderer::description() const { return impl_->context().description(); }
void GlRenderer::ReleaseContext() { impl_->context().Release(); }

}  // namespace splatcast::render_gl
