#include "mono_msckf/ros/png_unfilter.h"

#include <cstdlib>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

// The per-step helpers must be inlined into the step loop: a call per step (GCC at -O3 left
// predict() out of line) breaks the overlap of the two vectors' dependency chains.
#if defined(__GNUC__)
#define MONO_MSCKF_INLINE inline __attribute__((always_inline))
#else
#define MONO_MSCKF_INLINE inline
#endif

namespace mono_msckf {
namespace {

// One row, left to right. up: the decoded row above, nullptr for the first row.
bool unfilterRow(int type, const std::uint8_t* in, const std::uint8_t* up, std::uint8_t* out, std::uint32_t width) {
  switch (type) {
    case 0:
      std::memcpy(out, in, width);
      return true;
    case 1: {
      std::uint8_t a = 0;
      for (std::uint32_t x = 0; x < width; ++x) out[x] = a = static_cast<std::uint8_t>(in[x] + a);
      return true;
    }
    case 2:
      if (!up) {
        std::memcpy(out, in, width);
        return true;
      }
      for (std::uint32_t x = 0; x < width; ++x) out[x] = static_cast<std::uint8_t>(in[x] + up[x]);
      return true;
    case 3: {
      unsigned a = 0;
      for (std::uint32_t x = 0; x < width; ++x) {
        a = static_cast<std::uint8_t>(in[x] + ((a + (up ? up[x] : 0u)) >> 1));
        out[x] = static_cast<std::uint8_t>(a);
      }
      return true;
    }
    case 4: {
      if (!up) return unfilterRow(1, in, nullptr, out, width);  // Paeth of the first row is Sub
      int a = 0, c = 0;
      for (std::uint32_t x = 0; x < width; ++x) {
        const int b = up[x];
        // Paeth predictor with p = a + b - c: |p - a| = |b - c|, |p - b| = |a - c|, |p - c| = |a + b - 2c|.
        const int d = a - c, e = b - c;
        const int pa = std::abs(e), pb = std::abs(d), pc = std::abs(d + e);
        int predicted = pb <= pc ? b : c;
        predicted = (pa <= pb && pa <= pc) ? a : predicted;
        a = static_cast<std::uint8_t>(in[x] + predicted);
        out[x] = static_cast<std::uint8_t>(a);
        c = b;
      }
      return true;
    }
    default:
      return false;
  }
}

// Rows first..end-1, each after the one above it.
bool unfilterRows(const std::uint8_t* filtered, std::uint32_t width, std::uint32_t first, std::uint32_t end,
                  std::uint8_t* image, std::size_t stride) {
  const std::size_t row_bytes = std::size_t(width) + 1;
  for (std::uint32_t y = first; y < end; ++y) {
    const std::uint8_t* row = filtered + y * row_bytes;
    if (!unfilterRow(row[0], row + 1, y > 0 ? image + (y - 1) * stride : nullptr, image + y * stride, width))
      return false;
  }
  return true;
}

#if defined(__SSE2__)
// 16x16 bytes: row i of src (rows src_stride apart) becomes column i of dst.
void transpose16x16(const std::uint8_t* src, std::size_t src_stride, std::uint8_t* dst, std::size_t dst_stride) {
  __m128i r[16], t[16];
  for (int i = 0; i < 16; ++i) r[i] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i * src_stride));
  for (int i = 0; i < 8; ++i) {  // rows 2i, 2i+1 interleaved: columns 0-7, then 8-15
    t[2 * i] = _mm_unpacklo_epi8(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm_unpackhi_epi8(r[2 * i], r[2 * i + 1]);
  }
  for (int i = 0; i < 4; ++i) {  // rows 4i..4i+3, columns 4k..4k+3
    r[4 * i + 0] = _mm_unpacklo_epi16(t[4 * i], t[4 * i + 2]);
    r[4 * i + 1] = _mm_unpackhi_epi16(t[4 * i], t[4 * i + 2]);
    r[4 * i + 2] = _mm_unpacklo_epi16(t[4 * i + 1], t[4 * i + 3]);
    r[4 * i + 3] = _mm_unpackhi_epi16(t[4 * i + 1], t[4 * i + 3]);
  }
  for (int i = 0; i < 2; ++i)  // rows 8i..8i+7, columns 2m, 2m+1
    for (int k = 0; k < 4; ++k) {
      t[8 * i + 2 * k] = _mm_unpacklo_epi32(r[8 * i + k], r[8 * i + 4 + k]);
      t[8 * i + 2 * k + 1] = _mm_unpackhi_epi32(r[8 * i + k], r[8 * i + 4 + k]);
    }
  for (int m = 0; m < 8; ++m) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + (2 * m) * dst_stride), _mm_unpacklo_epi64(t[m], t[8 + m]));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + (2 * m + 1) * dst_stride), _mm_unpackhi_epi64(t[m], t[8 + m]));
  }
}

MONO_MSCKF_INLINE __m128i select(__m128i mask, __m128i if_set, __m128i if_clear) {
  return _mm_or_si128(_mm_and_si128(mask, if_set), _mm_andnot_si128(mask, if_clear));
}
MONO_MSCKF_INLINE __m128i absDiff(__m128i x, __m128i y) { return _mm_or_si128(_mm_subs_epu8(x, y), _mm_subs_epu8(y, x)); }
MONO_MSCKF_INLINE __m128i lessEqual(__m128i x, __m128i y) { return _mm_cmpeq_epi8(_mm_min_epu8(x, y), x); }

// The predictor of each lane's filter type, all four computed and the lane's one kept.
MONO_MSCKF_INLINE __m128i predict(__m128i a, __m128i b, __m128i c, const __m128i is_type[5]) {
  const __m128i average =
      _mm_sub_epi8(_mm_avg_epu8(a, b), _mm_and_si128(_mm_xor_si128(a, b), _mm_set1_epi8(1)));  // floor
  // Paeth: pa = |b - c|, pb = |a - c|, pc = |(a - c) + (b - c)|, which is pa + pb when a - c and b - c
  // have the same sign (saturated at 255, it still compares >= pa and pb) and |pa - pb| otherwise.
  const __m128i pa = absDiff(b, c), pb = absDiff(a, c);
  const __m128i zero = _mm_setzero_si128();
  const __m128i signs_differ =
      _mm_xor_si128(_mm_cmpeq_epi8(_mm_subs_epu8(c, a), zero), _mm_cmpeq_epi8(_mm_subs_epu8(c, b), zero));
  const __m128i pc = select(signs_differ, absDiff(pa, pb), _mm_adds_epu8(pa, pb));
  __m128i paeth = select(lessEqual(pb, pc), b, c);
  paeth = select(_mm_and_si128(lessEqual(pa, pb), lessEqual(pa, pc)), a, paeth);
  return _mm_or_si128(_mm_or_si128(_mm_and_si128(is_type[1], a), _mm_and_si128(is_type[2], b)),
                      _mm_or_si128(_mm_and_si128(is_type[3], average), _mm_and_si128(is_type[4], paeth)));
}

// Rows 0..16K-1 of filtered as a wavefront of K vectors (lane j of the block = lane j % 16 of vector
// j / 16). Each row is copied skewed (row j starts at column j), so column t of the skewed rows
// holds what every lane decodes at step t; 16x16 transposes turn those columns into vectors. The
// upper neighbour of lane j is lane j - 1 one step earlier: the vectors shifted up by one lane,
// with the row above the block (or zeros) entering lane 0.
template <int K>
bool unfilterBlock(const std::uint8_t* filtered, std::size_t row_bytes, const std::uint8_t* above_row,
                   std::uint32_t width, std::uint8_t* out, std::size_t stride, PngUnfilterScratch* s) {
  constexpr int kRows = 16 * K;
  const std::size_t steps = (std::size_t(width) + kRows - 1 + 15) / 16 * 16;
  s->skewed.resize(kRows * steps);
  s->steps.resize(kRows * steps);
  s->above.resize(steps + 1);
  alignas(16) std::uint8_t types[kRows];
  for (int j = 0; j < kRows; ++j) {
    types[j] = filtered[j * row_bytes];
    if (types[j] > 4) return false;
    std::uint8_t* row = &s->skewed[j * steps];
    std::memset(row, 0, j);
    std::memcpy(row + j, filtered + j * row_bytes + 1, width);
    std::memset(row + j + width, 0, steps - j - width);
  }
  // above[t + 1] is the upper neighbour of lane 0 at step t, above[t] its upper-left one.
  s->above[0] = 0;
  if (above_row)
    std::memcpy(&s->above[1], above_row, width);
  else
    std::memset(&s->above[1], 0, width);
  std::memset(&s->above[1 + width], 0, steps - width);
  for (int g = 0; g < K; ++g)
    for (std::size_t t = 0; t < steps; t += 16)
      transpose16x16(&s->skewed[16 * g * steps + t], steps, &s->steps[t * kRows + 16 * g], kRows);

  __m128i is_type[K][5], prev[K], prev2[K];
  for (int g = 0; g < K; ++g) {
    const __m128i type = _mm_load_si128(reinterpret_cast<const __m128i*>(types + 16 * g));
    for (int k = 0; k < 5; ++k) is_type[g][k] = _mm_cmpeq_epi8(type, _mm_set1_epi8(static_cast<char>(k)));
    prev[g] = prev2[g] = _mm_setzero_si128();  // left of column 0 and the lanes not started: zeros
  }
  for (std::size_t t = 0; t < steps; ++t) {
    __m128i next[K];
    for (int g = 0; g < K; ++g) {
      const int before = g == 0 ? 0 : g - 1;  // the vector whose last lane is above this one's lane 0
      const __m128i into_lane0_b = g == 0 ? _mm_cvtsi32_si128(s->above[t + 1]) : _mm_srli_si128(prev[before], 15);
      const __m128i into_lane0_c = g == 0 ? _mm_cvtsi32_si128(s->above[t]) : _mm_srli_si128(prev2[before], 15);
      const __m128i b = _mm_or_si128(_mm_slli_si128(prev[g], 1), into_lane0_b);
      const __m128i c = _mm_or_si128(_mm_slli_si128(prev2[g], 1), into_lane0_c);
      __m128i* v = reinterpret_cast<__m128i*>(&s->steps[t * kRows + 16 * g]);
      next[g] = _mm_add_epi8(_mm_loadu_si128(v), predict(prev[g], b, c, is_type[g]));
      _mm_storeu_si128(v, next[g]);
    }
    for (int g = 0; g < K; ++g) {
      prev2[g] = prev[g];
      prev[g] = next[g];
    }
  }
  for (int g = 0; g < K; ++g)
    for (std::size_t t = 0; t < steps; t += 16)
      transpose16x16(&s->steps[t * kRows + 16 * g], kRows, &s->skewed[16 * g * steps + t], steps);
  for (int j = 0; j < kRows; ++j) std::memcpy(out + j * stride, &s->skewed[j * steps + j], width);
  return true;
}
#endif

}  // namespace

bool unfilterPngGray(const std::uint8_t* filtered, std::uint32_t width, std::uint32_t height, std::uint8_t* image,
                     std::size_t stride, PngUnfilterScratch* scratch) {
  std::uint32_t y = 0;
#if defined(__SSE2__)
  const std::size_t row_bytes = std::size_t(width) + 1;
  // Two vectors per step: their dependency chains overlap (one 752x480 render frame decoded over and
  // over: 0.17 ms with two vectors, 0.23 ms with one, 0.20 ms with four; the row loop 0.90 ms).
  for (; y + 32 <= height; y += 32)
    if (!unfilterBlock<2>(filtered + y * row_bytes, row_bytes, y > 0 ? image + (y - 1) * stride : nullptr, width,
                          image + y * stride, stride, scratch))
      return false;
  for (; y + 16 <= height; y += 16)
    if (!unfilterBlock<1>(filtered + y * row_bytes, row_bytes, y > 0 ? image + (y - 1) * stride : nullptr, width,
                          image + y * stride, stride, scratch))
      return false;
#else
  (void)scratch;
#endif
  return unfilterRows(filtered, width, y, height, image, stride);
}

bool unfilterPngGrayRows(const std::uint8_t* filtered, std::uint32_t width, std::uint32_t height, std::uint8_t* image,
                         std::size_t stride) {
  return unfilterRows(filtered, width, 0, height, image, stride);
}

}  // namespace mono_msckf
