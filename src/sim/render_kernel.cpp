// Per-pixel ray-casting kernel of the simulator's renderer: its only implementation. Built by the
// package build (libmono_msckf_render_kernel.so) and called by mono_msckf_tools/render.py through
// ctypes. Plain C ABI, no dependencies.
//
// Per pixel: world ray = R_wc * (x_u, y_u, 1) (undistorted, so the image carries the lens
// distortion); the camera is inside the room, so the room hit is the slab exit; boxes are tested
// only inside their projected pixel window; texture coordinates from the hit point, mip level
// from the pixel footprint, trilinear lookup in the wrapped-border atlas; then gain, vignette and
// Gaussian image noise (counter-based hash, deterministic per seed and pixel).
#include <cmath>
#include <cstdint>
#include <vector>

namespace {

inline uint64_t mix64(uint64_t x) {
  x ^= x >> 30; x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27; x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}

// Approximately standard normal: sum of four 16-bit uniforms of one hash (Irwin-Hall, unit
// variance); cheap, and image noise needs no exact tails.
inline float gauss(uint64_t seed, uint64_t idx) {
  const uint64_t a = mix64(seed ^ (idx * 0x9e3779b97f4a7c15ULL));
  const float s = static_cast<float>((a & 0xffff) + ((a >> 16) & 0xffff) + ((a >> 32) & 0xffff) +
                                     (a >> 48));
  return (s * (1.0f / 65536.0f) - 2.0f) * 1.7320508f;
}

// floor without a libm call (the kernel calls it 6 times per pixel)
inline int ifloor(float x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<float>(i) ? 1 : 0);
}

// log2 to ~0.01 (enough to pick a mip level): exponent bits + a quadratic on the mantissa
inline float fast_log2(float x) {
  union { float f; uint32_t i; } u = {x};
  const float e = static_cast<float>(static_cast<int>((u.i >> 23) & 0xff) - 128);
  u.i = (u.i & 0x007fffff) | 0x3f800000;  // mantissa in [1, 2)
  const float m = u.f;
  return e + (-0.34484843f * m + 2.02466578f) * m - 0.67487759f;
}

inline float bilinear(const uint8_t* atlas, int atlas_w, float x, float y) {
  const int x0 = ifloor(x);
  const int y0 = ifloor(y);
  const float fx = x - x0, fy = y - y0;
  const uint8_t* p = atlas + static_cast<long>(y0) * atlas_w + x0;
  const float a = p[0] + fx * (p[1] - p[0]);
  const float b = p[atlas_w] + fx * (p[atlas_w + 1] - p[atlas_w]);
  return a + fy * (b - a);
}

inline float wrapf(float c, float size, float inv_size) {
  return c - size * static_cast<float>(ifloor(c * inv_size));
}

}  // namespace

extern "C" int mono_msckf_render(
    int h, int w, const float* rays, const float* inv_ray_norm, const float* foot_scale,
    const float* vignette, const double* R, const double* o, const double* room_min,
    const double* room_max, int n_boxes, const double* box_min, const double* box_max,
    const int* box_rect, const int* tex_id, const float* inv_texel, const float* off_u,
    const float* off_v, const float* surf_gain, const uint8_t* atlas, int atlas_w, int n_levels,
    const float* tile_x, const float* tile_y, int n_tex, int tile_size, float lod_bias,
    float global_gain, float noise_sigma, uint64_t noise_seed, float* t_out, int16_t* sid_out,
    uint8_t* out) {
  const double ox = o[0], oy = o[1], oz = o[2];
  // per-level constants (no divisions in the pixel loop)
  float lv_scale[32], lv_size[32], lv_inv_size[32];
  if (n_levels > 32 || n_levels < 2) return -1;
  for (int l = 0; l < n_levels; ++l) {
    lv_scale[l] = 1.0f / static_cast<float>(1 << l);
    lv_size[l] = static_cast<float>(tile_size >> l);
    lv_inv_size[l] = 1.0f / lv_size[l];
  }
#pragma omp parallel for schedule(dynamic, 8) if (h * w > 100000)
  for (int r = 0; r < h; ++r) {
    // Pass 1 over the row: world ray, its inverse, and the room exit (the camera is inside).
    std::vector<double> dir(3 * w), inv(3 * w), tbest(w);
    std::vector<int> sidv(w);
    for (int c = 0; c < w; ++c) {
      const float* ray = rays + 3 * (static_cast<long>(r) * w + c);
      double* d = &dir[3 * c];
      double* iv = &inv[3 * c];
      d[0] = R[0] * ray[0] + R[1] * ray[1] + R[2] * ray[2];
      d[1] = R[3] * ray[0] + R[4] * ray[1] + R[5] * ray[2];
      d[2] = R[6] * ray[0] + R[7] * ray[1] + R[8] * ray[2];
      double t = 1e30;
      int sid = 0;
      for (int a = 0; a < 3; ++a) {
        iv[a] = d[a] != 0.0 ? 1.0 / d[a] : 1e300;
        if (d[a] == 0.0) continue;
        const double ta = ((d[a] > 0 ? room_max[a] : room_min[a]) - o[a]) * iv[a];
        if (ta < t) { t = ta; sid = 2 * a + (d[a] > 0 ? 1 : 0); }
      }
      tbest[c] = t;
      sidv[c] = sid;
    }
    // Pass 2: each box whose projected window covers this row, over its columns only.
    for (int b = 0; b < n_boxes; ++b) {
      const int* rect = box_rect + 4 * b;  // r0, r1, c0, c1
      if (r < rect[0] || r >= rect[1]) continue;
      const double lo[3] = {box_min[3 * b] - ox, box_min[3 * b + 1] - oy, box_min[3 * b + 2] - oz};
      const double hi[3] = {box_max[3 * b] - ox, box_max[3 * b + 1] - oy, box_max[3 * b + 2] - oz};
      const int c1 = rect[3] < w ? rect[3] : w;
      for (int c = rect[2] > 0 ? rect[2] : 0; c < c1; ++c) {
        const double* iv = &inv[3 * c];
        double tn = -1e30, tf = tbest[c];
        int an = 0;
        for (int a = 0; a < 3; ++a) {
          double t1 = lo[a] * iv[a], t2 = hi[a] * iv[a];
          if (t1 > t2) { const double sw = t1; t1 = t2; t2 = sw; }
          if (t1 > tn) { tn = t1; an = a; }
          if (t2 < tf) tf = t2;
        }
        // entry before the exit, in front of the camera, closer than what was hit so far
        if (tn <= tf && tn > 0 && tn < tbest[c]) {
          tbest[c] = tn;
          sidv[c] = 6 * (b + 1) + 2 * an + (dir[3 * c + an] < 0 ? 1 : 0);
        }
      }
    }
    // Pass 3: texture coordinates, mip level, trilinear lookup, shading.
    for (int c = 0; c < w; ++c) {
      const long i = static_cast<long>(r) * w + c;
      const double* d = &dir[3 * c];
      // the room bounds every ray; anything else is a degenerate pose: keep coordinates bounded
      const double t = (tbest[c] > 0.0 && tbest[c] < 1e6) ? tbest[c] : 1.0;
      const int sid = sidv[c];
      const int axis = (sid % 6) / 2;
      const double X = ox + t * d[0], Y = oy + t * d[1], Z = oz + t * d[2];
      const double u = axis == 0 ? Y : X;
      const double v = axis == 2 ? Y : -Z;
      const float it = inv_texel[sid];
      const double cu = u * it + off_u[sid];
      const double cv = v * it + off_v[sid];
      // footprint = distance * pixel angle / sqrt(cos incidence); foot_scale = |ray| * angle
      const float cosv = static_cast<float>(std::fabs(d[axis])) * inv_ray_norm[i];
      const float foot = static_cast<float>(t) * foot_scale[i] /
                         std::sqrt(cosv > 0.03f ? cosv : 0.03f);  // sqrtss, no libm call
      const float ratio = foot * it;
      float lod = fast_log2(ratio > 1e-6f ? ratio : 1e-6f) + lod_bias;
      int l0 = ifloor(lod);
      if (l0 < 0) l0 = 0;
      if (l0 > n_levels - 2) l0 = n_levels - 2;
      float frac = lod - l0;
      frac = frac < 0 ? 0 : (frac > 1 ? 1 : frac);
      const int tx = tex_id[sid];
      float val = 0;
      // one lookup where the blend weight is (nearly) 0 or 1, e.g. wherever texels are magnified
      const int k_first = frac >= 0.996f ? 1 : 0;
      const int k_end = frac <= 0.004f ? 1 : 2;
      for (int k = k_first; k < k_end; ++k) {
        const int lv = l0 + k;
        const float s = lv_scale[lv];
        const float size = lv_size[lv];
        const float inv_size = lv_inv_size[lv];
        const float mx = tile_x[lv * n_tex + tx] + wrapf(static_cast<float>(cu) * s, size, inv_size) - 0.5f;
        const float my = tile_y[lv * n_tex + tx] + wrapf(static_cast<float>(cv) * s, size, inv_size) - 0.5f;
        const float sample = bilinear(atlas, atlas_w, mx, my);
        val = (k == k_first) ? sample : val + frac * (sample - val);
      }
      float g = val * surf_gain[sid] * vignette[i] * global_gain;
      if (noise_sigma > 0) g += noise_sigma * gauss(noise_seed, static_cast<uint64_t>(i));
      g += 0.5f;
      out[i] = static_cast<uint8_t>(g < 0 ? 0 : (g > 255 ? 255 : g));
      if (t_out) t_out[i] = static_cast<float>(t);
      if (sid_out) sid_out[i] = static_cast<int16_t>(sid);
    }
  }
  return 0;
}
