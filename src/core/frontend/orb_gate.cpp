#include "mono_msckf/core/frontend/orb_gate.h"

#include <cmath>
#include <cstdint>

#include <opencv2/imgproc.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace mono_msckf {

const char* toString(GateDecision d) {
  switch (d) {
    case GateDecision::kInlier: return "inlier";
    case GateDecision::kAmbiguousInlier: return "ambiguous_inlier";
    case GateDecision::kOutlier: return "outlier";
  }
  return "unknown";
}

const char* toString(OrbOrientation o) {
  switch (o) {
    case OrbOrientation::kNone: return "none";
    case OrbOrientation::kIntensityCentroid: return "intensity_centroid";
    case OrbOrientation::kGyro: return "gyro";
  }
  return "unknown";
}

const OptionList<OrbGateOptions>& orbGateOptionList() {
  using O = OrbGateOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("enabled", &O::enabled, checks::any<bool>(), "", "false: the paper's \"no gate\" baseline")
        .addEnum<OrbOrientation>("orientation", &O::orientation,
                                 {{"none", OrbOrientation::kNone},
                                  {"intensity_centroid", OrbOrientation::kIntensityCentroid},
                                  {"gyro", OrbOrientation::kGyro}},
                                 "pattern orientation: upright, ORB's intensity centroid, or the in-image roll "
                                 "from the gyro")
        .add("matched_peak", &O::matched_peak, checks::within(0.0, 256.0), "bits",
             "peak of the matched-pair Hamming distance distribution (measured on real EuRoC warps)")
        .add("matched_sigma", &O::matched_sigma, checks::positive<double>(), "bits", "its spread")
        .add("unmatched_peak", &O::unmatched_peak, checks::within(0.0, 256.0), "bits",
             "peak of the unmatched-pair distribution")
        .add("unmatched_sigma", &O::unmatched_sigma, checks::positive<double>(), "bits", "its spread")
        .add("box_px", &O::box_px,
             OptionCheck<int>{"odd, in [1, 9]", [](const int& v) { return v >= 1 && v <= 9 && v % 2 == 1; }}, "px",
             "side of the box whose sums the binary tests compare")
        .rule("unmatched_peak > matched_peak", [](const O& o) {
          return o.unmatched_peak > o.matched_peak ? std::string() : "unmatched_peak must be > matched_peak";
        });
    return l;
  }();
  return list;
}

std::string OrbGateOptions::validate() const { return orbGateOptionList().errorText(*this); }

void OrbGateOptions::print(std::ostream& os) const {
  os << "orb_gate:\n";
  orbGateOptionList().print(os, *this);
}

GateDecision classifyOrbDistance(int distance, const OrbGateOptions& o) {
  const double d = distance;
  if (d <= o.matched_peak) return GateDecision::kInlier;
  if (d >= o.unmatched_peak) return GateDecision::kOutlier;
  const double m_matched = (d - o.matched_peak) / o.matched_sigma;
  const double m_unmatched = (o.unmatched_peak - d) / o.unmatched_sigma;
  return m_matched < m_unmatched ? GateDecision::kAmbiguousInlier : GateDecision::kOutlier;
}

namespace {

// splitmix64: a fixed, portable generator (std::normal_distribution is implementation-defined, which
// would make the pattern, and so every distance, differ between standard libraries).
std::uint64_t splitmix64(std::uint64_t* state) {
  std::uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double uniform01(std::uint64_t* state) { return (splitmix64(state) >> 11) * (1.0 / 9007199254740992.0); }

// Box-Muller normal sample.
double normal(std::uint64_t* state) {
  double u1 = uniform01(state);
  while (u1 <= 1e-300) u1 = uniform01(state);
  const double u2 = uniform01(state);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

}  // namespace

OrbExtractor::OrbExtractor(int box_px, bool steer) : box_half_(box_px / 2), steer_(steer) {
  const int R = kPatchRadius;
  // Test points within radius R - 1 so that rotated and rounded points stay inside the radius-R disc.
  const double rmax2 = (R - 1.0) * (R - 1.0);
  const double sigma = (2 * R + 1) / 5.0;
  std::uint64_t state = 0x6d6f6e6f5f6f7262ull;  // "mono_orb"
  pattern_.reserve(256);
  while (pattern_.size() < 256) {
    std::array<int, 4> p;
    bool inside = true;
    for (int k = 0; k < 2 && inside; ++k) {
      const double x = std::round(normal(&state) * sigma);
      const double y = std::round(normal(&state) * sigma);
      inside = x * x + y * y <= rmax2;
      p[2 * k] = static_cast<int>(x);
      p[2 * k + 1] = static_cast<int>(y);
    }
    if (!inside || (p[0] == p[2] && p[1] == p[3])) continue;
    pattern_.push_back({static_cast<int8_t>(p[0]), static_cast<int8_t>(p[1]), static_cast<int8_t>(p[2]),
                        static_cast<int8_t>(p[3])});
  }
  for (std::size_t k = 0; k < 256; ++k)
    for (std::size_t i = 0; i < 4; ++i) pattern_xy_[i][k] = pattern_[k][i];
  disc_half_width_.resize(2 * R + 1);
  for (int dy = -R; dy <= R; ++dy)
    disc_half_width_[dy + R] = static_cast<int>(std::floor(std::sqrt(R * R - dy * dy + 0.25)));
}

namespace {
// Within half a pixel of the image: the descriptor is taken at the rounded point.
bool insideImage(const cv::Point2f& px, const cv::Size& size) {
  return px.x >= -0.5f && px.y >= -0.5f && px.x < size.width - 0.5f && px.y < size.height - 0.5f;
}
}  // namespace

void OrbExtractor::prepareImage(const cv::Mat& gray, OrbImage* out) const {
  CV_Assert(gray.type() == CV_8UC1);
  out->size = gray.size();
  out->pad = kPatchRadius + box_half_ + 2;
  cv::copyMakeBorder(gray, out->padded, out->pad, out->pad, out->pad, out->pad, cv::BORDER_REFLECT_101);
  cv::integral(out->padded, out->integral, CV_32S);
}

double OrbExtractor::orientation(const cv::Point2f& px) const {
  const int R = kPatchRadius;
  const int cx = cvRound(px.x) + image_.pad, cy = cvRound(px.y) + image_.pad;
  long m10 = 0, m01 = 0;
  for (int dy = -R; dy <= R; ++dy) {
    const unsigned char* row = image_.padded.ptr<unsigned char>(cy + dy) + cx;
    const int hw = disc_half_width_[dy + R];
    long sum_row = 0, sum_x = 0;
    for (int dx = -hw; dx <= hw; ++dx) {
      const int v = row[dx];
      sum_row += v;
      sum_x += dx * v;
    }
    m10 += sum_x;
    m01 += dy * sum_row;
  }
  return std::atan2(static_cast<double>(m01), static_cast<double>(m10));
}

bool OrbExtractor::compute(const cv::Point2f& px, OrbDescriptor* d) const {
  if (image_.integral.empty()) return false;
  if (!insideImage(px, image_.size)) return false;
  return computeAt(px, steer_ ? orientation(px) : 0.0, d);
}

bool OrbExtractor::computeAt(const cv::Point2f& px, double angle_rad, OrbDescriptor* d) const {
  if (image_.integral.empty() || !std::isfinite(angle_rad)) return false;
  if (!insideImage(px, image_.size)) return false;
  const float c = static_cast<float>(std::cos(angle_rad)), s = static_cast<float>(std::sin(angle_rad));
  // The box sum centred at offset o from the point: four reads of the integral image (which has one
  // extra leading row and column).
  const int step = static_cast<int>(image_.integral.step[0] / sizeof(int));
  const int h = box_half_;
  const int* centre = image_.integral.ptr<int>(cvRound(px.y) + image_.pad) + cvRound(px.x) + image_.pad;
  const int* top_left = centre - h * step - h;
  const int* top_right = centre - h * step + h + 1;
  const int* bottom_left = centre + (h + 1) * step - h;
  const int* bottom_right = centre + (h + 1) * step + h + 1;
  auto box = [&](int o) { return bottom_right[o] - top_right[o] - bottom_left[o] + top_left[o]; };
  // Offsets of the two test points of each pair from the centre, the pattern turned by the angle
  // and rounded to the nearest pixel (cvRound: round half to even, as _mm_cvtps_epi32).
  alignas(16) int first[256], second[256];
  if (angle_rad == 0.0) {
    for (int k = 0; k < 256; ++k) {
      const auto& p = pattern_[static_cast<std::size_t>(k)];
      first[k] = p[1] * step + p[0];
      second[k] = p[3] * step + p[2];
    }
  } else {
    const auto& x1 = pattern_xy_[0];
    const auto& y1 = pattern_xy_[1];
    const auto& x2 = pattern_xy_[2];
    const auto& y2 = pattern_xy_[3];
#if defined(__SSE2__)
    // The same float products and sums as the scalar branch, four pairs at a time; the offset
    // y * step + x is exact in float (|offset| < 2^24).
    const __m128 vc = _mm_set1_ps(c), vs = _mm_set1_ps(s), vstep = _mm_set1_ps(static_cast<float>(step));
    auto offsets = [&](const float* xs, const float* ys, int k) {
      const __m128 x = _mm_loadu_ps(xs + k), y = _mm_loadu_ps(ys + k);
      const __m128 xr = _mm_cvtepi32_ps(_mm_cvtps_epi32(_mm_sub_ps(_mm_mul_ps(vc, x), _mm_mul_ps(vs, y))));
      const __m128 yr = _mm_cvtepi32_ps(_mm_cvtps_epi32(_mm_add_ps(_mm_mul_ps(vs, x), _mm_mul_ps(vc, y))));
      return _mm_cvtps_epi32(_mm_add_ps(_mm_mul_ps(yr, vstep), xr));
    };
    for (int k = 0; k < 256; k += 4) {
      _mm_store_si128(reinterpret_cast<__m128i*>(first + k), offsets(x1.data(), y1.data(), k));
      _mm_store_si128(reinterpret_cast<__m128i*>(second + k), offsets(x2.data(), y2.data(), k));
    }
#else
    for (int k = 0; k < 256; ++k) {
      first[k] = cvRound(s * x1[k] + c * y1[k]) * step + cvRound(c * x1[k] - s * y1[k]);
      second[k] = cvRound(s * x2[k] + c * y2[k]) * step + cvRound(c * x2[k] - s * y2[k]);
    }
#endif
  }
  for (std::size_t w = 0; w < 4; ++w) {
    std::uint64_t word = 0;
    for (int j = 0; j < 64; ++j) {
      const int k = static_cast<int>(w) * 64 + j;
      word |= static_cast<std::uint64_t>(box(first[k]) < box(second[k])) << j;
    }
    (*d)[w] = word;
  }
  return true;
}

}  // namespace mono_msckf
