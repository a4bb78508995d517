#include "mono_msckf/core/frontend/anchor_refiner.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "mono_msckf/core/cpu_features.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) || defined(__i386__)
#define MONO_MSCKF_ANCHOR_AVX2 1
#include <immintrin.h>
#endif

namespace mono_msckf {

const OptionList<AnchorOptions>& anchorOptionList() {
  using O = AnchorOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("enabled", &O::enabled, checks::any<bool>(), "",
          "refine each KLT track against the patch it was first seen with (affine, drift-free); false: plain KLT")
        .add("window_px", &O::window_px,
             OptionCheck<int>{"odd and >= 5", [](const int& v) { return v >= 5 && v % 2 == 1; }}, "px",
             "square template side")
        .add("max_iterations", &O::max_iterations, checks::atLeast(1), "count", "Gauss-Newton iterations per frame")
        .add("epsilon_px", &O::epsilon_px, checks::positive<double>(), "px",
             "stop when an iteration moves the point less than this")
        .add("max_correction_px", &O::max_correction_px, checks::positive<double>(), "px",
             "a refined point further than this from the KLT result is refused (KLT kept, track re-anchored)")
        .add("min_ncc", &O::min_ncc, checks::interval(-1.0, true, 1.0, true), "",
             "aligned patches correlating less are refused (KLT kept, track re-anchored)")
        .add("max_stretch", &O::max_stretch, checks::interval(1.0, false, 4.0, true), "",
             "the warp stretching or shrinking the patch by more than this re-anchors the track at the current frame");
    return l;
  }();
  return list;
}

std::string AnchorOptions::validate() const { return anchorOptionList().errorText(*this); }

void AnchorOptions::print(std::ostream& os) const {
  os << "anchor:\n";
  anchorOptionList().print(os, *this);
}

namespace {

// Bilinear gray value at (x, y); the caller keeps 0 <= x < cols - 1 and 0 <= y < rows - 1.
inline float bilinear(const cv::Mat& img, float x, float y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = x - x0, fy = y - y0;
  const std::uint8_t* r0 = img.ptr<std::uint8_t>(y0) + x0;
  const std::uint8_t* r1 = img.ptr<std::uint8_t>(y0 + 1) + x0;
  const float top = r0[0] + fx * (r0[1] - r0[0]);
  const float bottom = r1[0] + fx * (r1[1] - r1[0]);
  return top + fy * (bottom - top);
}

inline bool inside(const cv::Mat& img, float x, float y) {
  return x >= 0.0f && y >= 0.0f && x < static_cast<float>(img.cols - 1) && y < static_cast<float>(img.rows - 1);
}

// Singular values of a 2x2 matrix, larger first.
Eigen::Vector2d singularValues(const Eigen::Matrix2d& A) {
  const Eigen::Matrix2d M = A.transpose() * A;
  const double tr = 0.5 * (M(0, 0) + M(1, 1));
  const double det = M.determinant();
  const double disc = std::sqrt(std::max(0.0, tr * tr - det));
  return Eigen::Vector2d(std::sqrt(std::max(0.0, tr + disc)), std::sqrt(std::max(0.0, tr - disc)));
}

// Dot products of w with the six steepest-descent arrays (sd, stride `padded`), plus sum(w),
// sum(w^2) and dot(w, values); every array has `padded` entries, a multiple of 4.
struct Sums {
  double sd[6];
  double w, ww, wv;
};

Sums dotProducts(const float* w, const float* values, const float* sd, std::size_t padded) {
  Sums out;
#if defined(__SSE2__)
  __m128 acc[9];
  for (__m128& a : acc) a = _mm_setzero_ps();
  for (std::size_t k = 0; k < padded; k += 4) {
    const __m128 wk = _mm_loadu_ps(w + k);
    for (int j = 0; j < 6; ++j) acc[j] = _mm_add_ps(acc[j], _mm_mul_ps(wk, _mm_loadu_ps(sd + j * padded + k)));
    acc[6] = _mm_add_ps(acc[6], wk);
    acc[7] = _mm_add_ps(acc[7], _mm_mul_ps(wk, wk));
    acc[8] = _mm_add_ps(acc[8], _mm_mul_ps(wk, _mm_loadu_ps(values + k)));
  }
  double r[9];
  for (int j = 0; j < 9; ++j) {
    alignas(16) float lane[4];
    _mm_store_ps(lane, acc[j]);
    r[j] = (static_cast<double>(lane[0]) + lane[1]) + (static_cast<double>(lane[2]) + lane[3]);
  }
#else
  double r[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  for (std::size_t k = 0; k < padded; ++k) {
    const double wk = w[k];
    for (int j = 0; j < 6; ++j) r[j] += wk * sd[j * padded + k];
    r[6] += wk;
    r[7] += wk * wk;
    r[8] += wk * values[k];
  }
#endif
  for (int j = 0; j < 6; ++j) out.sd[j] = r[j];
  out.w = r[6];
  out.ww = r[7];
  out.wv = r[8];
  return out;
}

// Bilinear samples of img at (a00 x + a01 y + b0, a10 x + a11 y + b1) for the window offsets
// (x, y) = (ox[k], oy[k]), k < count (a multiple of 4 on SSE2); the caller keeps every sample
// inside the image.
void sampleWarped(const cv::Mat& img, const float* ox, const float* oy, std::size_t count, float a00, float a01,
                  float a10, float a11, float b0, float b1, float* out) {
  const std::uint8_t* base = img.ptr<std::uint8_t>(0);
  const std::size_t step = img.step[0];
#if defined(__SSE2__)
  const __m128 va00 = _mm_set1_ps(a00), va01 = _mm_set1_ps(a01), vb0 = _mm_set1_ps(b0);
  const __m128 va10 = _mm_set1_ps(a10), va11 = _mm_set1_ps(a11), vb1 = _mm_set1_ps(b1);
  const __m128i low_byte = _mm_set1_epi32(0xFF);
  for (std::size_t k = 0; k < count; k += 4) {
    const __m128 x = _mm_loadu_ps(ox + k), y = _mm_loadu_ps(oy + k);
    const __m128 X = _mm_add_ps(_mm_add_ps(_mm_mul_ps(va00, x), _mm_mul_ps(va01, y)), vb0);
    const __m128 Y = _mm_add_ps(_mm_add_ps(_mm_mul_ps(va10, x), _mm_mul_ps(va11, y)), vb1);
    const __m128i xi = _mm_cvttps_epi32(X), yi = _mm_cvttps_epi32(Y);  // truncation = floor: X, Y >= 0
    const __m128 fx = _mm_sub_ps(X, _mm_cvtepi32_ps(xi)), fy = _mm_sub_ps(Y, _mm_cvtepi32_ps(yi));
    alignas(16) std::int32_t xs[4], ys[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(xs), xi);
    _mm_store_si128(reinterpret_cast<__m128i*>(ys), yi);
    std::int32_t top[4], bottom[4];  // the two horizontal neighbours of each sample, as 16 bits
    for (int l = 0; l < 4; ++l) {
      const std::uint8_t* p = base + static_cast<std::size_t>(ys[l]) * step + static_cast<std::size_t>(xs[l]);
      top[l] = p[0] | (p[1] << 8);
      bottom[l] = p[step] | (p[step + 1] << 8);
    }
    const __m128i t = _mm_loadu_si128(reinterpret_cast<const __m128i*>(top));
    const __m128i bt = _mm_loadu_si128(reinterpret_cast<const __m128i*>(bottom));
    const __m128 t0 = _mm_cvtepi32_ps(_mm_and_si128(t, low_byte)), t1 = _mm_cvtepi32_ps(_mm_srli_epi32(t, 8));
    const __m128 u0 = _mm_cvtepi32_ps(_mm_and_si128(bt, low_byte)), u1 = _mm_cvtepi32_ps(_mm_srli_epi32(bt, 8));
    const __m128 upper = _mm_add_ps(t0, _mm_mul_ps(fx, _mm_sub_ps(t1, t0)));
    const __m128 lower = _mm_add_ps(u0, _mm_mul_ps(fx, _mm_sub_ps(u1, u0)));
    _mm_storeu_ps(out + k, _mm_add_ps(upper, _mm_mul_ps(fy, _mm_sub_ps(lower, upper))));
  }
#else
  (void)base;
  (void)step;
  for (std::size_t k = 0; k < count; ++k)
    out[k] = bilinear(img, a00 * ox[k] + a01 * oy[k] + b0, a10 * ox[k] + a11 * oy[k] + b1);
#endif
}

#if defined(MONO_MSCKF_ANCHOR_AVX2)
// The same two kernels 8 samples at a time (AVX2 + FMA, chosen at run time). The gather reads 4
// bytes at each sample's top-left pixel where 2 are used: the image must extend at least 2 bytes
// past its last row (usesAvx2).
__attribute__((target("avx2,fma"))) Sums dotProductsAvx2(const float* w, const float* values, const float* sd,
                                                       std::size_t padded) {
  __m256 acc[9];
  for (__m256& a : acc) a = _mm256_setzero_ps();
  for (std::size_t k = 0; k < padded; k += 8) {
    const __m256 wk = _mm256_loadu_ps(w + k);
    for (int j = 0; j < 6; ++j) acc[j] = _mm256_fmadd_ps(wk, _mm256_loadu_ps(sd + j * padded + k), acc[j]);
    acc[6] = _mm256_add_ps(acc[6], wk);
    acc[7] = _mm256_fmadd_ps(wk, wk, acc[7]);
    acc[8] = _mm256_fmadd_ps(wk, _mm256_loadu_ps(values + k), acc[8]);
  }
  double r[9];
  for (int j = 0; j < 9; ++j) {
    alignas(32) float lane[8];
    _mm256_store_ps(lane, acc[j]);
    r[j] = ((static_cast<double>(lane[0]) + lane[1]) + (static_cast<double>(lane[2]) + lane[3])) +
           ((static_cast<double>(lane[4]) + lane[5]) + (static_cast<double>(lane[6]) + lane[7]));
  }
  Sums out;
  for (int j = 0; j < 6; ++j) out.sd[j] = r[j];
  out.w = r[6];
  out.ww = r[7];
  out.wv = r[8];
  return out;
}

__attribute__((target("avx2,fma"))) void sampleWarpedAvx2(const cv::Mat& img, const float* ox, const float* oy,
                                                        std::size_t count, float a00, float a01, float a10, float a11,
                                                        float b0, float b1, float* out) {
  const int* base = reinterpret_cast<const int*>(img.ptr<std::uint8_t>(0));
  const int step = static_cast<int>(img.step[0]);
  const __m256 va00 = _mm256_set1_ps(a00), va01 = _mm256_set1_ps(a01), vb0 = _mm256_set1_ps(b0);
  const __m256 va10 = _mm256_set1_ps(a10), va11 = _mm256_set1_ps(a11), vb1 = _mm256_set1_ps(b1);
  const __m256i vstep = _mm256_set1_epi32(step), low_byte = _mm256_set1_epi32(0xFF);
  for (std::size_t k = 0; k < count; k += 8) {
    const __m256 x = _mm256_loadu_ps(ox + k), y = _mm256_loadu_ps(oy + k);
    const __m256 X = _mm256_fmadd_ps(va00, x, _mm256_fmadd_ps(va01, y, vb0));
    const __m256 Y = _mm256_fmadd_ps(va10, x, _mm256_fmadd_ps(va11, y, vb1));
    const __m256i xi = _mm256_cvttps_epi32(X), yi = _mm256_cvttps_epi32(Y);  // truncation = floor: X, Y >= 0
    const __m256 fx = _mm256_sub_ps(X, _mm256_cvtepi32_ps(xi)), fy = _mm256_sub_ps(Y, _mm256_cvtepi32_ps(yi));
    const __m256i off = _mm256_add_epi32(_mm256_mullo_epi32(yi, vstep), xi);
    const __m256i t = _mm256_i32gather_epi32(base, off, 1);
    const __m256i bt = _mm256_i32gather_epi32(base, _mm256_add_epi32(off, vstep), 1);
    const __m256 t0 = _mm256_cvtepi32_ps(_mm256_and_si256(t, low_byte));
    const __m256 t1 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(t, 8), low_byte));
    const __m256 u0 = _mm256_cvtepi32_ps(_mm256_and_si256(bt, low_byte));
    const __m256 u1 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(bt, 8), low_byte));
    const __m256 upper = _mm256_fmadd_ps(fx, _mm256_sub_ps(t1, t0), t0);
    const __m256 lower = _mm256_fmadd_ps(fx, _mm256_sub_ps(u1, u0), u0);
    _mm256_storeu_ps(out + k, _mm256_fmadd_ps(fy, _mm256_sub_ps(lower, upper), upper));
  }
}

#endif

}  // namespace

bool AnchorRefiner::usesAvx2(const cv::Mat& img) {
#if defined(MONO_MSCKF_ANCHOR_AVX2)
  if (!cpuHasAvx2Fma()) return false;
  cv::Size whole;
  cv::Point ofs;
  img.locateROI(whole, ofs);
  return ofs.y + img.rows < whole.height || ofs.x + img.cols + 2 <= whole.width;
#else
  (void)img;
  return false;
#endif
}

AnchorRefiner::AnchorRefiner(const AnchorOptions& options) : window_px_(options.window_px), options_(options) {
  const int half = window_px_ / 2;
  for (int r = -half; r <= half; ++r) {
    for (int c = -half; c <= half; ++c) {
      offs_x_.push_back(static_cast<float>(c));
      offs_y_.push_back(static_cast<float>(r));
    }
  }
  n_ = offs_x_.size();
  padded_ = (n_ + 7) / 8 * 8;  // whole AVX2 (and SSE2) vectors
  // The padding repeats the window centre (a sample inside the image); its values are zeroed.
  offs_x_.resize(padded_, 0.0f);
  offs_y_.resize(padded_, 0.0f);
  warped_.assign(padded_, 0.0f);  // the padding stays 0: it adds nothing to the sums
  side_.resize(static_cast<std::size_t>((window_px_ + 2) * (window_px_ + 2)));
}

bool AnchorRefiner::anchor(const cv::Mat& gray, const cv::Point2f& px, AnchorPatch* patch) const {
  patch->valid = false;
  const int half = window_px_ / 2;
  const int side = window_px_ + 2;  // one pixel of margin on each side for the central differences
  const float x0 = px.x - static_cast<float>(half + 1), y0 = px.y - static_cast<float>(half + 1);
  if (!inside(gray, x0, y0) || !inside(gray, x0 + side - 1, y0 + side - 1)) return false;
  std::vector<float>& s = side_;
  for (int r = 0; r < side; ++r)
    for (int c = 0; c < side; ++c) s[r * side + c] = bilinear(gray, x0 + c, y0 + r);

  patch->values.assign(padded_, 0.0f);
  patch->sd.assign(6 * padded_, 0.0f);
  double mean = 0.0;
  for (int r = 0; r < window_px_; ++r)
    for (int c = 0; c < window_px_; ++c) mean += s[(r + 1) * side + (c + 1)];
  mean /= static_cast<double>(n_);
  double norm2 = 0.0;
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> sum = Eigen::Matrix<double, 6, 1>::Zero(), dot = sum;
  for (int r = 0; r < window_px_; ++r) {
    for (int c = 0; c < window_px_; ++c) {
      const std::size_t k = static_cast<std::size_t>(r * window_px_ + c);
      const int j = (r + 1) * side + (c + 1);
      const float v = static_cast<float>(s[j] - mean);
      const double gx = 0.5 * (s[j + 1] - s[j - 1]), gy = 0.5 * (s[j + side] - s[j - side]);
      const double x = offs_x_[k], y = offs_y_[k];
      Eigen::Matrix<double, 6, 1> d;
      d << gx * x, gx * y, gy * x, gy * y, gx, gy;
      for (int q = 0; q < 6; ++q) patch->sd[q * padded_ + k] = static_cast<float>(d(q));
      patch->values[k] = v;
      norm2 += static_cast<double>(v) * v;
      sum += d;
      dot += d * v;
      H.noalias() += d * d.transpose();
    }
  }
  // The residual is zero-mean (the patch offset is normalized out): the Hessian of the zero-mean
  // steepest-descent images.
  H -= sum * sum.transpose() / static_cast<double>(n_);
  // Textureless or one-directional (an edge): the translation is not pinned down.
  const Eigen::Matrix2d Ht = H.bottomRightCorner<2, 2>() / static_cast<double>(n_);
  const double tr = 0.5 * Ht.trace();
  const double min_eig = tr - std::sqrt(std::max(0.0, tr * tr - Ht.determinant()));
  if (!(min_eig > 1.0) || !(norm2 > 0.0)) return false;  // gray levels^2 / px^2 per pixel
  Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || ldlt.vectorD().minCoeff() <= 0.0) return false;
  patch->H_inv = ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  patch->sd_sum = sum;
  patch->sd_dot_values = dot;
  patch->norm = std::sqrt(norm2);
  patch->A.setIdentity();
  patch->b = Eigen::Vector2d(px.x, px.y);
  patch->valid = patch->H_inv.allFinite();
  return patch->valid;
}

AnchorRefiner::Result AnchorRefiner::refine(const cv::Mat& gray, const cv::Point2f& klt_px, AnchorPatch* patch,
                                            cv::Point2f* refined_px, double* ncc_out) const {
  *refined_px = klt_px;
  if (!patch->valid) return Result::kRefused;
  Eigen::Matrix2d A = patch->A;
  Eigen::Vector2d b(klt_px.x, klt_px.y);
  double ncc = -1.0;
  const double half = 0.5 * (window_px_ - 1);
  const double n = static_cast<double>(n_);
  [[maybe_unused]] const bool avx2 = usesAvx2(gray);
  for (int it = 0; it < options_.max_iterations; ++it) {
    const float a00 = static_cast<float>(A(0, 0)), a01 = static_cast<float>(A(0, 1));
    const float a10 = static_cast<float>(A(1, 0)), a11 = static_cast<float>(A(1, 1));
    const float b0 = static_cast<float>(b.x()), b1 = static_cast<float>(b.y());
    // The window's corners bound every warped sample (the warp is affine).
    for (int cx = -1; cx <= 1; cx += 2)
      for (int cy = -1; cy <= 1; cy += 2) {
        const float hx = static_cast<float>(cx * half), hy = static_cast<float>(cy * half);
        if (!inside(gray, a00 * hx + a01 * hy + b0, a10 * hx + a11 * hy + b1)) return Result::kRefused;
      }
#if defined(MONO_MSCKF_ANCHOR_AVX2)
    if (avx2)
      sampleWarpedAvx2(gray, offs_x_.data(), offs_y_.data(), padded_, a00, a01, a10, a11, b0, b1, warped_.data());
    else
#endif
      sampleWarped(gray, offs_x_.data(), offs_y_.data(), padded_, a00, a01, a10, a11, b0, b1, warped_.data());
    for (std::size_t k = n_; k < padded_; ++k) warped_[k] = 0.0f;  // the padding adds nothing to the sums
#if defined(MONO_MSCKF_ANCHOR_AVX2)
    const Sums s = avx2 ? dotProductsAvx2(warped_.data(), patch->values.data(), patch->sd.data(), padded_)
                        : dotProducts(warped_.data(), patch->values.data(), patch->sd.data(), padded_);
#else
    const Sums s = dotProducts(warped_.data(), patch->values.data(), patch->sd.data(), padded_);
#endif
    const double mean = s.w / n;
    const double var = s.ww - n * mean * mean;  // sum of (w - mean)^2
    if (!(var > 0.0)) return Result::kRefused;
    // values are zero-mean: sum (w - mean) v = sum w v
    ncc = s.wv / (std::sqrt(var) * patch->norm);
    // Residual e = gain (w - mean) - values, gain and offset matched to the template; the
    // steepest-descent sums follow from the dot products: sum sd e = gain (sum sd w - mean sum sd) - sum sd v.
    const double gain = patch->norm / std::sqrt(var);
    Eigen::Matrix<double, 6, 1> rhs;
    for (int j = 0; j < 6; ++j) rhs(j) = gain * (s.sd[j] - mean * patch->sd_sum(j)) - patch->sd_dot_values(j);
    const Eigen::Matrix<double, 6, 1> dp = patch->H_inv * rhs;
    // Inverse-compositional update: W(x) <- W(W_dp^-1(x)), W_dp(x) = (I + D) x + d.
    Eigen::Matrix2d M;
    M << 1.0 + dp(0), dp(1), dp(2), 1.0 + dp(3);
    if (!(std::abs(M.determinant()) > 1e-6)) return Result::kRefused;
    const Eigen::Matrix2d A_new = A * M.inverse();
    const Eigen::Vector2d b_new = b - A_new * dp.tail<2>();
    // Converged when the point stops moving; the linear part needs no tight convergence: it starts
    // from this frame's result at the next frame.
    const double move = (b_new - b).norm();
    A = A_new;
    b = b_new;
    if (!A.allFinite() || !b.allFinite()) return Result::kRefused;
    if (move < options_.epsilon_px) break;
  }
  if (ncc_out) *ncc_out = ncc;
  const Eigen::Vector2d correction = b - Eigen::Vector2d(klt_px.x, klt_px.y);
  if (!(correction.norm() <= options_.max_correction_px) || !(ncc >= options_.min_ncc)) return Result::kRefused;
  const Eigen::Vector2d sv = singularValues(A);
  patch->A = A;
  patch->b = b;
  *refined_px = cv::Point2f(static_cast<float>(b.x()), static_cast<float>(b.y()));
  if (sv(0) > options_.max_stretch || sv(1) * options_.max_stretch < 1.0) return Result::kRefinedReanchor;
  return Result::kRefined;
}

}  // namespace mono_msckf
