#include "mono_msckf/core/frontend/lucas_kanade.h"

#include "mono_msckf/core/cpu_features.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>

#if defined(__x86_64__) || defined(__i386__)
#define MONO_MSCKF_LK_X86 1
#include <immintrin.h>
#endif

namespace mono_msckf {

namespace {

// OpenCV's scale of A and b (FLT_SCALE in its tracker) and its fixed-point image scale (5 bits):
// b = sum (J - I) * 32 * dI * 2^-20.
constexpr float kNormalScale = 1.0f / (1 << 20);
constexpr float kResidualScale = 32.0f / (1 << 20);

// Entries per level of a cv::buildOpticalFlowPyramid output: 2 with derivatives (image, then its
// CV_16SC2 derivative, which the kernel does not read), 1 without.
int levelStride(const std::vector<cv::Mat>& pyramid) {
  return pyramid.size() >= 2 && pyramid[1].type() == CV_16SC2 ? 2 : 1;
}

// The pyramid's first `levels` images are 8-bit views into images with a border of at least
// `border` pixels on every side.
bool hasBorders(const std::vector<cv::Mat>& pyramid, int levels, int border) {
  const int stride = levelStride(pyramid);
  if (pyramid.size() < static_cast<std::size_t>(stride * (levels - 1) + 1)) return false;
  for (int level = 0; level < levels; ++level) {
    const cv::Mat& m = pyramid[static_cast<std::size_t>(stride * level)];
    if (m.empty() || m.type() != CV_8UC1) return false;
    cv::Size whole;
    cv::Point ofs;
    m.locateROI(whole, ofs);
    if (ofs.x < border || ofs.y < border || whole.width - ofs.x - m.cols < border ||
        whole.height - ofs.y - m.rows < border)
      return false;
  }
  return true;
}

#if defined(MONO_MSCKF_LK_X86)

#define MONO_MSCKF_AVX2 __attribute__((target("avx2,fma")))

MONO_MSCKF_AVX2 inline __m256 loadGray8(const std::uint8_t* p) {
  return _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))));
}

MONO_MSCKF_AVX2 inline float horizontalSum(__m256 v) {
  const __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(t, _mm_shuffle_ps(t, t, 1)));
}

MONO_MSCKF_AVX2 inline __m256 bilinear(__m256 w00, __m256 w01, __m256 w10, __m256 w11, __m256 v00, __m256 v01,
                                       __m256 v10, __m256 v11) {
  return _mm256_fmadd_ps(w11, v11, _mm256_fmadd_ps(w10, v10, _mm256_fmadd_ps(w01, v01, _mm256_mul_ps(w00, v00))));
}

// Row y of m, which may be negative or past the last row: a view's border rows (cv::Mat::ptr
// asserts 0 <= y < rows in debug builds of OpenCV).
template <typename T>
inline const T* rowInBorder(const cv::Mat& m, int y) {
  return reinterpret_cast<const T*>(m.data + static_cast<std::ptrdiff_t>(y) * static_cast<std::ptrdiff_t>(m.step[0]));
}

// floor(v) as an int; false for NaN and for values no image coordinate can have (the cast would
// overflow).
inline bool floorToInt(float v, int* out) {
  if (!(std::abs(v) < 1e7f)) return false;
  *out = static_cast<int>(std::floor(v));
  return true;
}

// Whether the pixels read for a window at integer top-left (ix, iy) stay inside the bordered image
// of `m` (border >= win): `margin` pixels around the window (1 for the template's gradients, 0 for
// the image it is sought in), `padded` columns, one more row and column for the bilinear neighbour.
inline bool windowInside(const cv::Mat& m, int ix, int iy, int win, int padded, int margin) {
  return ix - margin >= -win && iy - margin >= -win && ix - margin + padded <= m.cols + win - 1 &&
         iy + win + margin <= m.rows + win - 1;
}

// A window over the image edge: OpenCV's derivative images are 0 outside the image, so the border
// (a mirror image that does not move with the scene) adds no gradient there. The window pixels
// whose bilinear footprint is not wholly inside the image get the gradient OpenCV interpolates:
// the footprint's inside pixels' Scharr derivatives (the image edge reflected, as OpenCV's are).
void edgeGradients(const cv::Mat& I, int ix, int iy, int win, int padded, float a, float b, float* Tx, float* Ty) {
  for (int r = 0; r < win; ++r) {
    for (int c = 0; c < win; ++c) {
      const int x0 = ix + c, y0 = iy + r;
      if (x0 >= 0 && y0 >= 0 && x0 + 1 <= I.cols - 1 && y0 + 1 <= I.rows - 1) continue;
      float gx = 0.0f, gy = 0.0f;
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          const int x = x0 + dx, y = y0 + dy;
          if (x < 0 || y < 0 || x > I.cols - 1 || y > I.rows - 1) continue;
          const std::uint8_t* up = rowInBorder<std::uint8_t>(I, y - 1) + x;
          const std::uint8_t* mid = rowInBorder<std::uint8_t>(I, y) + x;
          const std::uint8_t* down = rowInBorder<std::uint8_t>(I, y + 1) + x;
          const int sx = 3 * (up[1] - up[-1]) + 10 * (mid[1] - mid[-1]) + 3 * (down[1] - down[-1]);
          const int sy = 3 * (down[-1] - up[-1]) + 10 * (down[0] - up[0]) + 3 * (down[1] - up[1]);
          const float w = (dx ? a : 1.0f - a) * (dy ? b : 1.0f - b);
          gx += w * static_cast<float>(sx);
          gy += w * static_cast<float>(sy);
        }
      }
      Tx[r * padded + c] = gx;
      Ty[r * padded + c] = gy;
    }
  }
}

MONO_MSCKF_AVX2 void trackAvx2(const std::vector<cv::Mat>& prev_pyramid, const std::vector<cv::Mat>& next_pyramid,
                               const std::vector<cv::Point2f>& prev_px, const LucasKanadeParams& p, int max_level,
                               std::vector<cv::Point2f>* next_px, std::vector<unsigned char>* status) {
  const int win = p.window_px;
  const int chunks = (win + 7) / 8;
  const int padded = 8 * chunks;
  const float half = 0.5f * static_cast<float>(win - 1);
  const int max_iterations = std::min(std::max(p.max_iterations, 0), 100);
  const double eps = std::min(std::max(p.epsilon_px, 0.0), 10.0);
  const float eps2 = static_cast<float>(eps * eps);
  const float area2 = 2.0f * static_cast<float>(win * win);
  // The previous image interpolated over the window plus a 1-pixel margin: row q holds window row
  // q - 1, entry e window column e - 1, `padded` entries computed, the rest of the row stays 0.
  const int patch_step = padded + 8;
  std::vector<float> patch(static_cast<std::size_t>((win + 2) * patch_step), 0.0f);
  std::vector<float> tmpl(static_cast<std::size_t>(3 * win * padded));
  float* const Tv = tmpl.data();
  float* const Tx = Tv + win * padded;
  float* const Ty = Tx + win * padded;
  // Lanes past the window's width in the last chunk of a row: zero gradient.
  alignas(32) float mask_values[8];
  for (int l = 0; l < 8; ++l) mask_values[l] = (8 * (chunks - 1) + l < win) ? 1.0f : 0.0f;
  const __m256 tail_mask = _mm256_load_ps(mask_values);

  const int prev_stride = levelStride(prev_pyramid), next_stride = levelStride(next_pyramid);
  const __m256 three = _mm256_set1_ps(3.0f), ten = _mm256_set1_ps(10.0f);
  status->assign(prev_px.size(), 1);
  for (std::size_t i = 0; i < prev_px.size(); ++i) {
    cv::Point2f& out = (*next_px)[i];
    for (int level = max_level; level >= 0; --level) {
      const cv::Mat& I = prev_pyramid[static_cast<std::size_t>(prev_stride * level)];
      const cv::Mat& J = next_pyramid[static_cast<std::size_t>(next_stride * level)];
      const float scale = 1.0f / static_cast<float>(1 << level);
      cv::Point2f prev = prev_px[i] * scale;
      cv::Point2f next = level == max_level ? out * scale : out * 2.0f;
      out = next;
      prev -= cv::Point2f(half, half);
      int ix = 0, iy = 0;
      if (!floorToInt(prev.x, &ix) || !floorToInt(prev.y, &iy) || !windowInside(I, ix, iy, win, padded, 1)) {
        if (level == 0) (*status)[i] = 0;
        continue;
      }
      const float a = prev.x - static_cast<float>(ix), b = prev.y - static_cast<float>(iy);
      __m256 w00 = _mm256_set1_ps((1.0f - a) * (1.0f - b)), w01 = _mm256_set1_ps(a * (1.0f - b));
      __m256 w10 = _mm256_set1_ps((1.0f - a) * b), w11 = _mm256_set1_ps(a * b);
      __m256 a11 = _mm256_setzero_ps(), a12 = _mm256_setzero_ps(), a22 = _mm256_setzero_ps();
      const std::size_t istep = I.step[0];
      for (int q = 0; q < win + 2; ++q) {
        const std::uint8_t* irow = rowInBorder<std::uint8_t>(I, iy - 1 + q) + ix - 1;
        for (int c = 0; c < chunks; ++c) {
          const std::uint8_t* ip = irow + 8 * c;
          _mm256_storeu_ps(patch.data() + q * patch_step + 8 * c,
                           bilinear(w00, w01, w10, w11, loadGray8(ip), loadGray8(ip + 1), loadGray8(ip + istep),
                                    loadGray8(ip + istep + 1)));
        }
      }
      // Scharr on the interpolated patch: the same gradients as interpolating the pyramid's Scharr
      // derivative image (both are linear filters, so they commute), from a quarter of the memory.
      for (int r = 0; r < win; ++r) {
        const float* up = patch.data() + r * patch_step;
        const float* mid = up + patch_step;
        const float* down = mid + patch_step;
        for (int c = 0; c < chunks; ++c) {
          const int e = 8 * c;
          const __m256 v = _mm256_loadu_ps(mid + e + 1);
          const __m256 ul = _mm256_loadu_ps(up + e), uc = _mm256_loadu_ps(up + e + 1), ur = _mm256_loadu_ps(up + e + 2);
          const __m256 ml = _mm256_loadu_ps(mid + e), mr = _mm256_loadu_ps(mid + e + 2);
          const __m256 dl = _mm256_loadu_ps(down + e), dc = _mm256_loadu_ps(down + e + 1);
          const __m256 dr = _mm256_loadu_ps(down + e + 2);
          __m256 gx = _mm256_fmadd_ps(three, _mm256_add_ps(_mm256_sub_ps(ur, ul), _mm256_sub_ps(dr, dl)),
                                      _mm256_mul_ps(ten, _mm256_sub_ps(mr, ml)));
          __m256 gy = _mm256_fmadd_ps(three, _mm256_add_ps(_mm256_sub_ps(dl, ul), _mm256_sub_ps(dr, ur)),
                                      _mm256_mul_ps(ten, _mm256_sub_ps(dc, uc)));
          if (c == chunks - 1) {
            gx = _mm256_mul_ps(gx, tail_mask);
            gy = _mm256_mul_ps(gy, tail_mask);
          }
          const int k = r * padded + 8 * c;
          _mm256_storeu_ps(Tv + k, v);
          _mm256_storeu_ps(Tx + k, gx);
          _mm256_storeu_ps(Ty + k, gy);
        }
      }
      if (!(ix >= 0 && iy >= 0 && ix + win <= I.cols - 1 && iy + win <= I.rows - 1))
        edgeGradients(I, ix, iy, win, padded, a, b, Tx, Ty);
      for (int k = 0; k < win * padded; k += 8) {
        const __m256 gx = _mm256_loadu_ps(Tx + k), gy = _mm256_loadu_ps(Ty + k);
        a11 = _mm256_fmadd_ps(gx, gx, a11);
        a12 = _mm256_fmadd_ps(gx, gy, a12);
        a22 = _mm256_fmadd_ps(gy, gy, a22);
      }
      const float A11 = horizontalSum(a11) * kNormalScale, A12 = horizontalSum(a12) * kNormalScale;
      const float A22 = horizontalSum(a22) * kNormalScale;
      float det = A11 * A22 - A12 * A12;
      const float min_eig = (A22 + A11 - std::sqrt((A11 - A22) * (A11 - A22) + 4.0f * A12 * A12)) / area2;
      if (min_eig < static_cast<float>(p.min_eig) || det < FLT_EPSILON) {
        if (level == 0) (*status)[i] = 0;
        continue;
      }
      const float inv_det = 1.0f / det;
      next -= cv::Point2f(half, half);
      cv::Point2f prev_delta(0.0f, 0.0f);
      const std::size_t jstep = J.step[0];
      for (int it = 0; it < max_iterations; ++it) {
        int jx = 0, jy = 0;
        if (!floorToInt(next.x, &jx) || !floorToInt(next.y, &jy) || !windowInside(J, jx, jy, win, padded, 0)) {
          if (level == 0) (*status)[i] = 0;
          break;
        }
        const float ja = next.x - static_cast<float>(jx), jb = next.y - static_cast<float>(jy);
        w00 = _mm256_set1_ps((1.0f - ja) * (1.0f - jb));
        w01 = _mm256_set1_ps(ja * (1.0f - jb));
        w10 = _mm256_set1_ps((1.0f - ja) * jb);
        w11 = _mm256_set1_ps(ja * jb);
        __m256 b1 = _mm256_setzero_ps(), b2 = _mm256_setzero_ps();
        for (int r = 0; r < win; ++r) {
          const std::uint8_t* jrow = rowInBorder<std::uint8_t>(J, jy + r) + jx;
          for (int c = 0; c < chunks; ++c) {
            const std::uint8_t* jp = jrow + 8 * c;
            const __m256 v = bilinear(w00, w01, w10, w11, loadGray8(jp), loadGray8(jp + 1), loadGray8(jp + jstep),
                                      loadGray8(jp + jstep + 1));
            const int k = r * padded + 8 * c;
            const __m256 diff = _mm256_sub_ps(v, _mm256_loadu_ps(Tv + k));
            b1 = _mm256_fmadd_ps(diff, _mm256_loadu_ps(Tx + k), b1);
            b2 = _mm256_fmadd_ps(diff, _mm256_loadu_ps(Ty + k), b2);
          }
        }
        const float B1 = horizontalSum(b1) * kResidualScale, B2 = horizontalSum(b2) * kResidualScale;
        const cv::Point2f delta((A12 * B2 - A22 * B1) * inv_det, (A12 * B1 - A11 * B2) * inv_det);
        next += delta;
        out = next + cv::Point2f(half, half);
        if (delta.x * delta.x + delta.y * delta.y <= eps2) break;
        if (it > 0 && std::abs(delta.x + prev_delta.x) < 0.01f && std::abs(delta.y + prev_delta.y) < 0.01f) {
          out -= delta * 0.5f;
          break;
        }
        prev_delta = delta;
      }
    }
  }
}

#endif  // MONO_MSCKF_LK_X86

}  // namespace

bool lucasKanadeAvailable() {
#if defined(MONO_MSCKF_LK_X86)
  return cpuHasAvx2Fma();
#else
  return false;
#endif
}

bool trackLucasKanade(const std::vector<cv::Mat>& prev_pyramid, const std::vector<cv::Mat>& next_pyramid,
                      const std::vector<cv::Point2f>& prev_px, const LucasKanadeParams& params,
                      std::vector<cv::Point2f>* next_px, std::vector<unsigned char>* status) {
  if (!lucasKanadeAvailable() || next_px->size() != prev_px.size() || params.window_px < 1 ||
      params.window_px % 2 == 0 || params.max_level < 0)
    return false;
  // cv::calcOpticalFlowPyrLK also uses no more levels than both pyramids have.
  auto levels_of = [](const std::vector<cv::Mat>& pyr) {
    const int stride = levelStride(pyr);
    return (static_cast<int>(pyr.size()) + stride - 1) / stride;
  };
  const int levels = std::min(levels_of(prev_pyramid), levels_of(next_pyramid));
  const int max_level = std::min(params.max_level, levels - 1);
  if (max_level < 0 || !hasBorders(prev_pyramid, max_level + 1, params.window_px) ||
      !hasBorders(next_pyramid, max_level + 1, params.window_px))
    return false;
#if defined(MONO_MSCKF_LK_X86)
  trackAvx2(prev_pyramid, next_pyramid, prev_px, params, max_level, next_px, status);
  return true;
#else
  (void)status;
  return false;
#endif
}

}  // namespace mono_msckf
