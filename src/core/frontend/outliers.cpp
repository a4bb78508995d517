#include "mono_msckf/core/frontend/outliers.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>

namespace mono_msckf {

const char* toString(RansacMethod m) {
  switch (m) {
    case RansacMethod::kNone: return "none";
    case RansacMethod::kTwoPoint: return "two_point";
    case RansacMethod::kEssential: return "essential";
  }
  return "unknown";
}

const OptionList<RansacOptions>& ransacOptionList() {
  using O = RansacOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.addEnum<RansacMethod>("method", &O::method,
                            {{"none", RansacMethod::kNone},
                             {"two_point", RansacMethod::kTwoPoint},
                             {"essential", RansacMethod::kEssential}},
                            "two_point: gyro-compensated 2-point; essential: 5-point")
        .add("threshold_px", &O::threshold_px, checks::positive<double>(), "px",
             "inlier: epipolar distance below this (px at the focal length)")
        .add("confidence", &O::confidence, checks::interval(0.0, true, 1.0, true), "",
             "probability of an outlier-free sample (adaptive iterations)")
        .add("max_iterations", &O::max_iterations, checks::atLeast(1), "count", "RANSAC iterations at most")
        .add("static_displacement_px", &O::static_displacement_px, checks::atLeast(0.0), "px",
             "median rotation-compensated motion below this: pure-rotation model")
        .add("min_pairs", &O::min_pairs, checks::atLeast(5), "count", "fewer tracked pairs: keep all (not enough to judge)")
        .add("seed", &O::seed, checks::any<std::uint32_t>(), "", "random seed (deterministic results), >= 0");
    return l;
  }();
  return list;
}

std::string RansacOptions::validate() const { return ransacOptionList().errorText(*this); }

void RansacOptions::print(std::ostream& os) const {
  os << "ransac:\n";
  ransacOptionList().print(os, *this);
}

namespace {

int adaptiveIterations(double inlier_ratio, int sample_size, double confidence, int max_iterations) {
  const double w = std::pow(std::min(std::max(inlier_ratio, 1e-3), 1.0 - 1e-9), sample_size);
  const double n = std::log(1.0 - confidence) / std::log(1.0 - w);
  return std::min(max_iterations, std::max(1, static_cast<int>(std::ceil(n))));
}

// Residual (px) of the pure-rotation model with a small rotation correction delta:
// x_prev ~ pi(a + delta x a), a = R x_cur with unit depth.
double rotationResidual(const Vec3& a, const Eigen::Vector2d& b, const Vec3& delta, double f) {
  const Vec3 p = a + delta.cross(a);
  if (!(p.z() > 1e-9)) return 1e9;
  return f * (b - p.head<2>() / p.z()).norm();
}

// Linearized least squares for delta from a set of pairs: pi(a + delta x a) - pi(a) ~ Jpi (-[a]x) delta.
bool solveDelta(const std::vector<Vec3>& a, const std::vector<Eigen::Vector2d>& b, const std::vector<int>& idx,
                Vec3* delta) {
  Mat3 H = Mat3::Zero();
  Vec3 g = Vec3::Zero();
  for (int i : idx) {
    const Vec3& ai = a[static_cast<std::size_t>(i)];
    Eigen::Matrix<double, 2, 3> Jpi;
    Jpi << 1.0, 0.0, -ai.x(), 0.0, 1.0, -ai.y();
    const Eigen::Matrix<double, 2, 3> J = -Jpi * skew(ai);
    const Eigen::Vector2d r = b[static_cast<std::size_t>(i)] - ai.head<2>();
    H += J.transpose() * J;
    g += J.transpose() * r;
  }
  if (std::abs(H.determinant()) < 1e-18) return false;
  *delta = H.ldlt().solve(g);
  return delta->allFinite();
}

// Pure rotation (+ small correction) RANSAC; returns the inlier count and the median residual.
int rotationRansac(const std::vector<Vec3>& a, const std::vector<Eigen::Vector2d>& b, double f, double threshold_px,
                   const RansacOptions& opt, std::mt19937* rng, std::vector<unsigned char>* inlier,
                   double* median_residual, int* iterations) {
  const int n = static_cast<int>(a.size());
  std::uniform_int_distribution<int> pick(0, n - 1);
  Vec3 best_delta = Vec3::Zero();
  int best = -1;
  int needed = opt.max_iterations;
  std::vector<int> idx(2);
  auto count = [&](const Vec3& d) {
    int c = 0;
    for (int i = 0; i < n; ++i) c += rotationResidual(a[i], b[i], d, f) < threshold_px;
    return c;
  };
  best = count(Vec3::Zero());  // the gyro alone is a hypothesis too
  needed = adaptiveIterations(static_cast<double>(best) / n, 2, opt.confidence, opt.max_iterations);
  int it = 0;
  for (; it < needed; ++it) {
    idx[0] = pick(*rng);
    do idx[1] = pick(*rng); while (idx[1] == idx[0]);
    Vec3 d;
    if (!solveDelta(a, b, idx, &d)) continue;
    const int c = count(d);
    if (c > best) {
      best = c;
      best_delta = d;
      needed = adaptiveIterations(static_cast<double>(best) / n, 2, opt.confidence, opt.max_iterations);
    }
  }
  // Refit on the inliers, keep it if it is not worse.
  std::vector<int> in;
  for (int i = 0; i < n; ++i)
    if (rotationResidual(a[i], b[i], best_delta, f) < threshold_px) in.push_back(i);
  Vec3 refined;
  if (in.size() >= 2 && solveDelta(a, b, in, &refined) && count(refined) >= best) best_delta = refined;
  std::vector<double> res(static_cast<std::size_t>(n));
  best = 0;
  for (int i = 0; i < n; ++i) {
    res[i] = rotationResidual(a[i], b[i], best_delta, f);
    (*inlier)[i] = res[i] < threshold_px;
    best += (*inlier)[i];
  }
  std::nth_element(res.begin(), res.begin() + n / 2, res.end());
  *median_residual = res[static_cast<std::size_t>(n / 2)];
  *iterations = it;
  return best;
}

// Epipolar distance (px) of b (prev, unit depth) to the line of a (= R x_cur) for direction t.
inline double epipolarResidual(const Vec3& t, const Vec3& a, const Vec3& b, double f) {
  const Vec3 l = t.cross(a);
  const double nl = std::hypot(l.x(), l.y());
  if (nl < 1e-12) return 0.0;
  return f * std::abs(b.dot(l)) / nl;
}

// Epipolar distance with a small rotation correction delta applied to a.
inline double correctedResidual(const Vec3& t, const Vec3& delta, const Vec3& a, const Vec3& b, double f) {
  return epipolarResidual(t, a + delta.cross(a), b, f);
}

// Signed algebraic version of correctedResidual, for least squares.
inline double signedResidual(const Vec3& t, const Vec3& delta, const Vec3& a, const Vec3& b, double f) {
  const Vec3 ac = a + delta.cross(a);
  const Vec3 l = t.cross(ac);
  const double nl = std::hypot(l.x(), l.y());
  if (nl < 1e-12) return 0.0;
  return f * b.dot(l) / nl;
}

// Joint refinement of the translation direction and a small correction of the gyro rotation on the
// inliers (Levenberg-Marquardt, numeric Jacobian, 6 parameters with t renormalized): a gyro off by a
// few tenths of a degree (bias, time offset) otherwise pushes good pairs off their epipolar lines.
void refineRotationAndTranslation(const std::vector<Vec3>& a, const std::vector<Vec3>& b,
                                  const std::vector<int>& idx, double f, Vec3* t, Vec3* delta) {
  if (idx.size() < 8) return;
  const int m = static_cast<int>(idx.size());
  Eigen::VectorXd e(m);
  Eigen::MatrixXd J(m, 6);
  auto cost = [&](const Vec3& tt, const Vec3& dd) {
    double c = 0.0;
    for (int k = 0; k < m; ++k) {
      const double r = signedResidual(tt, dd, a[idx[k]], b[idx[k]], f);
      c += r * r;
    }
    return c;
  };
  double lambda = 1e-3;
  double c0 = cost(*t, *delta);
  for (int it = 0; it < 6; ++it) {
    for (int k = 0; k < m; ++k) {
      const Vec3& ak = a[idx[k]];
      const Vec3& bk = b[idx[k]];
      e[k] = signedResidual(*t, *delta, ak, bk, f);
      for (int j = 0; j < 6; ++j) {
        Vec3 tt = *t, dd = *delta;
        const double h = 1e-7;
        if (j < 3) dd[j] += h; else tt[j - 3] += h;
        J(k, j) = (signedResidual(tt, dd, ak, bk, f) - e[k]) / h;
      }
    }
    Eigen::Matrix<double, 6, 6> H = J.transpose() * J;
    const Eigen::Matrix<double, 6, 1> g = J.transpose() * e;
    bool improved = false;
    for (int tries = 0; tries < 5 && !improved; ++tries) {
      Eigen::Matrix<double, 6, 6> A = H;
      A.diagonal() += lambda * (H.diagonal().array() + 1e-9).matrix();
      const Eigen::Matrix<double, 6, 1> dx = -A.ldlt().solve(g);
      if (!dx.allFinite()) return;
      const Vec3 dn = *delta + dx.head<3>();
      Vec3 tn = *t + dx.tail<3>();
      if (tn.norm() < 1e-9) return;
      tn.normalize();
      const double c1 = cost(tn, dn);
      if (c1 < c0) {
        *delta = dn;
        *t = tn;
        lambda *= 0.3;
        improved = c0 - c1 > 1e-9 * c0;
        c0 = c1;
        if (!improved) return;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) return;
  }
}

int twoPointRansac(const std::vector<Vec3>& a, const std::vector<Vec3>& b, double f, const RansacOptions& opt,
                   std::mt19937* rng, std::vector<unsigned char>* inlier, Vec3* t_best, int* iterations) {
  const int n = static_cast<int>(a.size());
  std::vector<Vec3> c(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) c[i] = a[i].cross(b[i]);
  std::uniform_int_distribution<int> pick(0, n - 1);
  auto count = [&](const Vec3& t) {
    int k = 0;
    for (int i = 0; i < n; ++i) k += epipolarResidual(t, a[i], b[i], f) < opt.threshold_px;
    return k;
  };
  int best = -1;
  Vec3 tb = Vec3::UnitZ();
  int needed = opt.max_iterations;
  int it = 0;
  for (; it < needed; ++it) {
    const int i = pick(*rng);
    int j = pick(*rng);
    while (j == i) j = pick(*rng);
    Vec3 t = c[i].cross(c[j]);
    const double nt = t.norm();
    if (nt < 1e-15) continue;
    t /= nt;
    const int k = count(t);
    if (k > best) {
      best = k;
      tb = t;
      needed = adaptiveIterations(static_cast<double>(best) / n, 2, opt.confidence, opt.max_iterations);
    }
  }
  // Refit t and a small rotation correction on the inliers found with a looser threshold (a slightly
  // wrong gyro rotation spreads good pairs around their lines), then classify with the refined model.
  Vec3 delta = Vec3::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> in;
    const double loose = (pass == 0 ? 3.0 : 1.5) * opt.threshold_px;
    for (int i = 0; i < n; ++i)
      if (correctedResidual(tb, delta, a[i], b[i], f) < loose) in.push_back(i);
    refineRotationAndTranslation(a, b, in, f, &tb, &delta);
  }
  best = 0;
  for (int i = 0; i < n; ++i) {
    (*inlier)[i] = correctedResidual(tb, delta, a[i], b[i], f) < opt.threshold_px;
    best += (*inlier)[i];
  }
  *t_best = tb;
  *iterations = it;
  return best;
}

}  // namespace

RansacResult rejectOutliers(const std::vector<Eigen::Vector2d>& x_prev, const std::vector<Eigen::Vector2d>& x_cur,
                            const Mat3& R_cprev_ccur, double focal_px, const RansacOptions& options,
                            std::vector<unsigned char>* inlier) {
  RansacResult result;
  const std::size_t n = std::min(x_prev.size(), x_cur.size());
  inlier->assign(n, 1);
  if (options.method == RansacMethod::kNone || static_cast<int>(n) < options.min_pairs) {
    result.inliers = static_cast<int>(n);
    return result;
  }
  std::mt19937 rng(options.seed);

  if (options.method == RansacMethod::kEssential) {
    std::vector<cv::Point2d> p0(n), p1(n);
    for (std::size_t i = 0; i < n; ++i) {
      p0[i] = cv::Point2d(x_prev[i].x(), x_prev[i].y());
      p1[i] = cv::Point2d(x_cur[i].x(), x_cur[i].y());
    }
    cv::Mat mask;
    cv::Mat E = cv::findEssentialMat(p0, p1, 1.0, cv::Point2d(0, 0), cv::RANSAC, options.confidence,
                                     options.threshold_px / focal_px, mask);
    result.inliers = 0;
    if (E.empty() || mask.empty()) return result;  // keep everything: no model
    for (std::size_t i = 0; i < n; ++i) {
      (*inlier)[i] = mask.at<unsigned char>(static_cast<int>(i)) ? 1 : 0;
      result.inliers += (*inlier)[i];
    }
    return result;
  }

  // Two-point: rotate the current bearings into the previous camera frame with the gyro rotation.
  std::vector<Vec3> a(n), b(n);
  std::vector<Eigen::Vector2d> b2(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 r = R_cprev_ccur * Vec3(x_cur[i].x(), x_cur[i].y(), 1.0);
    a[i] = r.z() > 1e-9 ? Vec3(r / r.z()) : r;
    b[i] = Vec3(x_prev[i].x(), x_prev[i].y(), 1.0);
    b2[i] = x_prev[i];
  }
  // Pure-rotation check first: small parallax makes the translation direction unobservable. Skipped
  // when the gyro-compensated motion is clearly large (it would only burn iterations); capped at 50
  // iterations otherwise (the model is tested for being nearly exact, not searched for).
  std::vector<double> disp(n);
  for (std::size_t i = 0; i < n; ++i) disp[i] = rotationResidual(a[i], b2[i], Vec3::Zero(), focal_px);
  std::nth_element(disp.begin(), disp.begin() + n / 2, disp.end());
  const double median_gyro_only = disp[n / 2];
  std::vector<unsigned char> rot_inlier(n);
  double median_residual = 1e9;
  int it = 0;
  int rot_inliers = 0;
  if (median_gyro_only < 10.0 + 10.0 * options.static_displacement_px) {
    RansacOptions rot_opt = options;
    rot_opt.max_iterations = std::min(options.max_iterations, 50);
    rot_inliers = rotationRansac(a, b2, focal_px, options.threshold_px + options.static_displacement_px, rot_opt, &rng,
                                 &rot_inlier, &median_residual, &it);
  }
  if (median_residual < options.static_displacement_px) {
    *inlier = rot_inlier;
    result.inliers = rot_inliers;
    result.static_model = true;
    result.iterations = it;
    return result;
  }
  result.inliers = twoPointRansac(a, b, focal_px, options, &rng, inlier, &result.t_dir, &result.iterations);
  return result;
}

}  // namespace mono_msckf
