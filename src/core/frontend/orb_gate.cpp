#include "mono_msckf/core/frontend/orb_gate.h"

#include <cmath>
#include <cstdint>

#include <opencv2/imgproc.hpp>

namespace mono_msckf {

const char* toString(GateDecision d) {
  switch (d) {
    case GateDecision::kInlier: return "inlier";
    case GateDecision::kAmbiguousInlier: return "ambiguous_inlier";
    case GateDecision::kOutlier: return "outlier";
  }
  return "unknown";
}

std::string OrbGateOptions::validate() const {
  if (!(matched_peak >= 0.0 && matched_peak <= 256.0)) return "orb_gate.matched_peak: must be in [0, 256]";
  if (!(unmatched_peak > matched_peak && unmatched_peak <= 256.0))
    return "orb_gate.unmatched_peak: must be in (matched_peak, 256]";
  if (!(matched_sigma > 0.0)) return "orb_gate.matched_sigma: must be > 0";
  if (!(unmatched_sigma > 0.0)) return "orb_gate.unmatched_sigma: must be > 0";
  if (!(blur_sigma_px > 0.0 && blur_sigma_px <= 5.0)) return "orb_gate.blur_sigma_px: must be in (0, 5]";
  return std::string();
}

void OrbGateOptions::print(std::ostream& os) const {
  os << "orb_gate: " << (enabled ? "on" : "off") << ", orientation "
     << (orientation == OrbOrientation::kIntensityCentroid ? "intensity_centroid" : "none") << ", matched " << matched_peak << " +- " << matched_sigma
     << ", unmatched " << unmatched_peak << " +- " << unmatched_sigma << ", blur sigma " << blur_sigma_px
     << " px\n";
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

OrbExtractor::OrbExtractor(double blur_sigma_px, bool steer) : blur_sigma_(blur_sigma_px), steer_(steer) {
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
  disc_half_width_.resize(2 * R + 1);
  for (int dy = -R; dy <= R; ++dy)
    disc_half_width_[dy + R] = static_cast<int>(std::floor(std::sqrt(R * R - dy * dy + 0.25)));
}

void OrbExtractor::prepare(const cv::Mat& gray) {
  CV_Assert(gray.type() == CV_8UC1);
  size_ = gray.size();
  pad_ = kPatchRadius + 2;
  cv::copyMakeBorder(gray, padded_, pad_, pad_, pad_, pad_, cv::BORDER_REFLECT_101);
  cv::GaussianBlur(padded_, smoothed_, cv::Size(7, 7), blur_sigma_, blur_sigma_, cv::BORDER_REFLECT_101);
}

double OrbExtractor::orientation(const cv::Point2f& px) const {
  const int R = kPatchRadius;
  const int cx = cvRound(px.x) + pad_, cy = cvRound(px.y) + pad_;
  long m10 = 0, m01 = 0;
  for (int dy = -R; dy <= R; ++dy) {
    const unsigned char* row = padded_.ptr<unsigned char>(cy + dy) + cx;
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
  if (smoothed_.empty()) return false;
  if (!(px.x >= -0.5f && px.y >= -0.5f && px.x < size_.width - 0.5f && px.y < size_.height - 0.5f)) return false;
  const double angle = steer_ ? orientation(px) : 0.0;
  const float c = static_cast<float>(std::cos(angle)), s = static_cast<float>(std::sin(angle));
  const int cx = cvRound(px.x) + pad_, cy = cvRound(px.y) + pad_;
  const unsigned char* center = smoothed_.ptr<unsigned char>(cy) + cx;
  const int step = static_cast<int>(smoothed_.step[0]);
  d->fill(0);
  for (int k = 0; k < 256; ++k) {
    const auto& p = pattern_[static_cast<std::size_t>(k)];
    const int x1 = cvRound(c * p[0] - s * p[1]), y1 = cvRound(s * p[0] + c * p[1]);
    const int x2 = cvRound(c * p[2] - s * p[3]), y2 = cvRound(s * p[2] + c * p[3]);
    const bool bit = center[y1 * step + x1] < center[y2 * step + x2];
    (*d)[static_cast<std::size_t>(k >> 6)] |= static_cast<std::uint64_t>(bit) << (k & 63);
  }
  return true;
}

}  // namespace mono_msckf
