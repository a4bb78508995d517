#include "frontend_orb_pairs.h"

#include <cmath>
#include <random>

#include "frontend_test_data.h"
#include "mono_msckf/core/frontend/detector.h"
#include "mono_msckf/core/frontend/tracker.h"

namespace mono_msckf {
namespace test {

namespace {

void addWrongPairs(const OrbExtractor& e0, const OrbExtractor& e1, const std::vector<cv::Point2f>& p0,
                   const std::vector<cv::Point2f>& p1, const cv::Size& size, std::mt19937* rng, OrbPairSets* out) {
  std::vector<OrbDescriptor> d0(p0.size()), d1(p1.size());
  for (std::size_t i = 0; i < p0.size(); ++i) {
    e0.compute(p0[i], &d0[i]);
    e1.compute(p1[i], &d1[i]);
  }
  const std::size_t n = p0.size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = n - 1 - i;
    if (j == i) continue;
    out->reversed.push_back(hammingDistance(d0[i], d1[j]));
  }
  std::uniform_real_distribution<double> len(5.0, 30.0), ang(0.0, 2.0 * M_PI);
  for (std::size_t i = 0; i < n; ++i) {
    for (int tries = 0; tries < 10; ++tries) {
      const double l = len(*rng), a = ang(*rng);
      const cv::Point2f q(p1[i].x + static_cast<float>(l * std::cos(a)), p1[i].y + static_cast<float>(l * std::sin(a)));
      if (q.x < 0 || q.y < 0 || q.x > size.width - 1 || q.y > size.height - 1) continue;
      OrbDescriptor d;
      e1.compute(q, &d);
      out->shifted.push_back(hammingDistance(d0[i], d));
      out->shift_px.push_back(l);
      break;
    }
  }
}

}  // namespace

OrbPairSets collectOrbPairs(int frame_pairs, int warps, unsigned seed, bool steer) {
  OrbPairSets out;
  const EurocFrames frames = loadEurocFrames();
  if (frames.images.size() < 2) return out;
  const CameraModel cam = eurocCalibration().cameraModel();
  std::mt19937 rng(seed);
  DetectorOptions dopt;
  dopt.max_features = 300;
  GridDetector det(dopt);
  KltOptions kopt;
  KltTracker klt(kopt);
  OrbExtractor e0(5, steer), e1(5, steer);

  // Adjacent real frames.
  const int step = std::max(1, static_cast<int>(frames.images.size() - 1) / std::max(1, frame_pairs));
  for (int k = 0; k < frame_pairs && (k * step + 1) < static_cast<int>(frames.images.size()); ++k) {
    const cv::Mat& a = frames.images[k * step];
    const cv::Mat& b = frames.images[k * step + 1];
    std::vector<cv::Point2f> p0, p1;
    det.detect(a, {}, &p0);
    std::vector<cv::Mat> pa, pb;
    klt.buildPyramid(a, &pa);
    klt.buildPyramid(b, &pb);
    std::vector<unsigned char> ok;
    klt.track(pa, pb, b.size(), p0, nullptr, &p1, &ok);
    e0.prepare(a);
    e1.prepare(b);
    std::vector<cv::Point2f> q0, q1;
    for (std::size_t i = 0; i < p0.size(); ++i) {
      if (!ok[i]) continue;
      OrbDescriptor d0, d1;
      e0.compute(p0[i], &d0);
      e1.compute(p1[i], &d1);
      out.klt_true.push_back(hammingDistance(d0, d1));
      q0.push_back(p0[i]);
      q1.push_back(p1[i]);
    }
    addWrongPairs(e0, e1, q0, q1, b.size(), &rng, &out);
  }

  // Rotation warps with noise: true correspondence known.
  std::uniform_real_distribution<double> deg(0.5, 3.0), comp(-1.0, 1.0);
  for (int w = 0; w < warps; ++w) {
    const cv::Mat& base = frames.images[(w * 37) % frames.images.size()];
    const Vec3 axis = Vec3(comp(rng), comp(rng), 0.5 * comp(rng)).normalized();
    const Mat3 R = expSO3(axis * deg(rng) * M_PI / 180.0);
    cv::Mat valid;
    const cv::Mat warped = warpByRotation(base, cam, R, 2.0, seed + 11 * w, &valid);
    std::vector<cv::Point2f> p0, pred, p1;
    det.detect(base, {}, &p0);
    predictWithRotation(cam, R, p0, &pred);
    std::vector<cv::Mat> pa, pb;
    klt.buildPyramid(base, &pa);
    klt.buildPyramid(warped, &pb);
    std::vector<unsigned char> ok;
    klt.track(pa, pb, warped.size(), p0, &pred, &p1, &ok);
    e0.prepare(base);
    e1.prepare(warped);
    std::vector<cv::Point2f> q0, q1;
    for (std::size_t i = 0; i < p0.size(); ++i) {
      cv::Point2f truth;
      if (!ok[i] || !trueWarpedPosition(cam, R, p0[i], &truth)) continue;
      if (!valid.at<unsigned char>(cvRound(truth.y), cvRound(truth.x))) continue;
      if (std::hypot(truth.x - p1[i].x, truth.y - p1[i].y) > 0.5) continue;
      OrbDescriptor d0, d1;
      e0.compute(p0[i], &d0);
      e1.compute(p1[i], &d1);
      out.warp_true.push_back(hammingDistance(d0, d1));
      q0.push_back(p0[i]);
      q1.push_back(p1[i]);
    }
    addWrongPairs(e0, e1, q0, q1, warped.size(), &rng, &out);
  }
  return out;
}

DistanceStats distanceStats(const std::vector<int>& d) {
  DistanceStats s;
  s.n = d.size();
  if (d.empty()) return s;
  std::vector<double> hist(257, 0.0);
  double sum = 0.0, sum2 = 0.0;
  for (int v : d) {
    hist[static_cast<std::size_t>(std::min(256, std::max(0, v)))] += 1.0;
    sum += v;
    sum2 += static_cast<double>(v) * v;
  }
  s.mean = sum / d.size();
  s.stddev = std::sqrt(std::max(0.0, sum2 / d.size() - s.mean * s.mean));
  double best = -1.0;
  for (int b = 0; b <= 256; ++b) {
    double acc = 0.0;
    for (int k = -2; k <= 2; ++k)
      if (b + k >= 0 && b + k <= 256) acc += hist[static_cast<std::size_t>(b + k)];
    if (acc > best) {
      best = acc;
      s.mode = b;
    }
  }
  return s;
}

}  // namespace test
}  // namespace mono_msckf
