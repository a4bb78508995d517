#include "mono_msckf/core/init/sfm.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <unordered_map>

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "mono_msckf/core/init/dense_lm.h"

namespace mono_msckf {
namespace init {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

Vec3 bearing(const Vec2& uv) { return Vec3(uv.x(), uv.y(), 1.0).normalized(); }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

std::string fmt(const char* f, double a, double b) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), f, a, b);
  return buf;
}

// All observations of a track inside the keyframes, in keyframe order.
using TrackMap = std::map<std::uint64_t, std::vector<std::pair<int, Vec2>>>;

TrackMap collectTracks(const std::vector<FeatureFrame>& kfs) {
  TrackMap tracks;
  for (int k = 0; k < static_cast<int>(kfs.size()); ++k)
    for (const FeatureObservation& o : kfs[k].features) tracks[o.id].emplace_back(k, o.uv_norm);
  return tracks;
}

// uv of a track in keyframes a and b, if seen in both.
bool pairOf(const std::vector<std::pair<int, Vec2>>& obs, int a, int b, Vec2* ua, Vec2* ub) {
  bool fa = false, fb = false;
  for (const auto& o : obs) {
    if (o.first == a) { *ua = o.second; fa = true; }
    if (o.first == b) { *ub = o.second; fb = true; }
  }
  return fa && fb;
}

// Angle (deg) between the rays of obs seen from the posed cameras: the largest pairwise one.
double maxRayAngleDeg(const std::vector<CameraPose>& cams, const std::vector<std::pair<int, Vec2>>& obs,
                      const std::vector<char>& posed) {
  std::vector<Vec3> rays;
  for (const auto& o : obs)
    if (posed[o.first]) rays.push_back(cams[o.first].R_w_c * bearing(o.second));
  double best = 0.0;
  for (size_t i = 0; i < rays.size(); ++i)
    for (size_t j = i + 1; j < rays.size(); ++j)
      best = std::max(best, std::acos(std::min(1.0, rays[i].dot(rays[j]))));
  return best * kRadToDeg;
}

// Bundle adjustment: poses of every keyframe but the reference (6 each) and inverse depths.
class BundleAdjustment : public LmProblem {
 public:
  BundleAdjustment(SfmResult* s, const SfmOptions& o) : s_(s), o_(o) {
    const int n = static_cast<int>(s->cams.size());
    pose_col_.assign(n, -1);
    int c = 0;
    for (int k = 0; k < n; ++k)
      if (k != s->reference) { pose_col_[k] = c; c += 6; }
    rho_col0_ = c;
    dim_ = c + static_cast<int>(s->landmarks.size());
    // The scale gauge: the distance between the reference and the last keyframe stays as it is.
    last_ = n - 1;
    baseline_ = (s->cams[last_].p_c_in_w - s->cams[s->reference].p_c_in_w).norm();
    inv_sigma_ = o.focal_px / o.pixel_noise_px;
  }
  int dim() const override { return dim_; }
  int diagonalTail() const override { return static_cast<int>(s_->landmarks.size()); }
  double linearize(Eigen::MatrixXd* H, Eigen::VectorXd* g) override { return evaluate(H, g); }
  double cost() const override { return const_cast<BundleAdjustment*>(this)->evaluate(nullptr, nullptr); }
  void saveState() override {
    saved_cams_ = s_->cams;
    saved_rho_.clear();
    for (const auto& l : s_->landmarks) saved_rho_.push_back(l.rho);
  }
  void restoreState() override {
    s_->cams = saved_cams_;
    for (size_t j = 0; j < saved_rho_.size(); ++j) s_->landmarks[j].rho = saved_rho_[j];
  }
  void plus(const Eigen::VectorXd& dx) override {
    for (size_t k = 0; k < s_->cams.size(); ++k) {
      if (pose_col_[k] < 0) continue;
      s_->cams[k].R_w_c = expSO3(dx.segment<3>(pose_col_[k])) * s_->cams[k].R_w_c;
      s_->cams[k].p_c_in_w += dx.segment<3>(pose_col_[k] + 3);
    }
    for (size_t j = 0; j < s_->landmarks.size(); ++j) {
      // Inverse depth stays positive: a step through zero is halved back.
      double r = s_->landmarks[j].rho + dx(rho_col0_ + static_cast<int>(j));
      if (r <= 1e-6) r = 0.5 * s_->landmarks[j].rho;
      s_->landmarks[j].rho = r;
    }
  }

  // Residual statistics at the current state, in pixels.
  void stats(double* rms, double* max_px, int* n) const {
    double ss = 0.0, mx = 0.0;
    int cnt = 0;
    for (const SfmLandmark& l : s_->landmarks)
      for (const auto& ob : l.obs) {
        InvDepthReprojection rp;
        if (!reprojectInvDepth(s_->cams[l.anchor], l.uv_anchor, l.rho, s_->cams[ob.first], ob.second, &rp, false))
          continue;
        const double e = rp.r.norm() * o_.focal_px;
        ss += e * e;
        mx = std::max(mx, e);
        ++cnt;
      }
    *rms = cnt ? std::sqrt(ss / cnt) : 0.0;
    *max_px = mx;
    *n = cnt;
  }

 private:
  double evaluate(Eigen::MatrixXd* H, Eigen::VectorXd* g) {
    double cost = 0.0;
    const double k_huber = o_.huber_px / o_.pixel_noise_px;  // in whitened units
    Eigen::Matrix<double, 2, 13> J;
    for (size_t j = 0; j < s_->landmarks.size(); ++j) {
      const SfmLandmark& l = s_->landmarks[j];
      for (const auto& ob : l.obs) {
        InvDepthReprojection rp;
        if (!reprojectInvDepth(s_->cams[l.anchor], l.uv_anchor, l.rho, s_->cams[ob.first], ob.second, &rp,
                               H != nullptr)) {
          cost += 0.5 * k_huber * k_huber * 4.0;  // a point behind the camera: flat, large penalty
          continue;
        }
        const Eigen::Vector2d r = rp.r * inv_sigma_;
        const double e = r.norm();
        // Huber: quadratic inside k, linear outside; IRLS weight sqrt(w) on r and J.
        const double w = e <= k_huber ? 1.0 : k_huber / e;
        cost += e <= k_huber ? 0.5 * e * e : k_huber * (e - 0.5 * k_huber);
        if (!H) continue;
        const double sw = std::sqrt(w) * inv_sigma_;
        J.leftCols<6>() = rp.J_anchor * sw;
        J.middleCols<6>(6) = rp.J_target * sw;
        J.col(12) = rp.J_rho * sw;
        const Eigen::Vector2d rw = rp.r * sw;
        const int cols[3] = {pose_col_[l.anchor], pose_col_[ob.first], rho_col0_ + static_cast<int>(j)};
        const int widths[3] = {6, 6, 1};
        accumulateNormal<3>(J, rw, cols, widths, H, g);
      }
    }
    // Scale gauge as a stiff prior (reference pose is constant, so only the last pose enters).
    const Vec3 d = s_->cams[last_].p_c_in_w - s_->cams[s_->reference].p_c_in_w;
    const double kw = 1e4;
    const double rs = kw * (d.norm() - baseline_);
    cost += 0.5 * rs * rs;
    if (H && pose_col_[last_] >= 0) {
      Eigen::MatrixXd Js = kw * d.transpose() / d.norm();
      Eigen::VectorXd r1(1);
      r1(0) = rs;
      const int cols[1] = {pose_col_[last_] + 3};
      const int widths[1] = {3};
      accumulateNormal<1>(Js, r1, cols, widths, H, g);
    }
    return cost;
  }

  SfmResult* s_;
  SfmOptions o_;
  std::vector<int> pose_col_;
  int rho_col0_ = 0, dim_ = 0, last_ = 0;
  double baseline_ = 1.0, inv_sigma_ = 1.0;
  std::vector<CameraPose> saved_cams_;
  std::vector<double> saved_rho_;
};

// Gauss-Newton on one camera pose (left perturbation, as the bundle adjustment) from 3D-2D matches,
// with weights from the robust loss: Huber at thr_norm (a few outliers lose their pull), or, when
// hard is set, 0/1 (points beyond thr_norm are dropped). Returns the number of points within
// thr_norm at the final pose.
int refinePose(const std::vector<Vec3>& X_in_v, const std::vector<Vec2>& uv, double thr_norm, bool hard,
               int iterations, CameraPose* pose) {
  int inliers = 0;
  for (int it = 0; it <= iterations; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    const Mat3 R_c_v = pose->R_w_c.transpose();
    inliers = 0;
    for (size_t i = 0; i < X_in_v.size(); ++i) {
      const Vec3 d = X_in_v[i] - pose->p_c_in_w;
      const Vec3 Y = R_c_v * d;
      if (!(Y.z() > 1e-6)) continue;
      const double iz = 1.0 / Y.z();
      const Vec2 r = Vec2(Y.x() * iz, Y.y() * iz) - uv[i];
      const double e = r.norm();
      if (e <= thr_norm) ++inliers;
      if (it == iterations) continue;  // the last pass only counts
      const double w = e <= thr_norm ? 1.0 : (hard ? 0.0 : thr_norm / e);
      if (w == 0.0) continue;
      Eigen::Matrix<double, 2, 3> duv_dY;
      duv_dY << iz, 0.0, -Y.x() * iz * iz, 0.0, iz, -Y.y() * iz * iz;
      Eigen::Matrix<double, 2, 6> J;
      J.leftCols<3>() = duv_dY * R_c_v * skew(d);
      J.rightCols<3>() = -duv_dY * R_c_v;
      H.noalias() += w * J.transpose() * J;
      g.noalias() += w * J.transpose() * r;
    }
    if (it == iterations) break;
    const Eigen::Matrix<double, 6, 1> dx = H.ldlt().solve(-g);
    if (!dx.allFinite()) return 0;
    pose->R_w_c = expSO3(dx.head<3>()) * pose->R_w_c;
    pose->p_c_in_w += dx.tail<3>();
    if (dx.norm() < 1e-10) iterations = it + 1;  // converged: one more pass to count
  }
  return inliers;
}

// Pose of a keyframe from triangulated points (normalized coords, so K = I), seeded with a
// neighbour's pose. Keyframes are 0.1 s apart, so the seed is close: a robust Gauss-Newton from it
// is tried first (a fraction of RANSAC's cost). Points triangulated from two close views are
// noisy, so 20-40 % of them lie beyond the threshold even at the true pose; when more than half
// do, the seed or the matches are bad and RANSAC PnP decides.
bool solvePnp(const std::vector<Vec3>& X_in_v, const std::vector<Vec2>& uv, double thr_norm, int min_points,
              CameraPose* pose) {
  if (static_cast<int>(X_in_v.size()) < min_points) return false;
  CameraPose refined = *pose;
  const int n = static_cast<int>(X_in_v.size());
  refinePose(X_in_v, uv, thr_norm, false, 8, &refined);
  const int inliers = refinePose(X_in_v, uv, thr_norm, true, 3, &refined);
  if (inliers >= min_points && 2 * inliers >= n && refined.R_w_c.allFinite() && refined.p_c_in_w.allFinite()) {
    *pose = refined;
    return true;
  }
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (size_t i = 0; i < X_in_v.size(); ++i) {
    obj.emplace_back(X_in_v[i].x(), X_in_v[i].y(), X_in_v[i].z());
    img.emplace_back(uv[i].x(), uv[i].y());
  }
  // OpenCV wants X_c = R X_v + t.
  const Mat3 R_c_v = pose->R_w_c.transpose();
  const Vec3 t = -R_c_v * pose->p_c_in_w;
  cv::Mat Rcv, rvec, tvec;
  cv::eigen2cv(R_c_v, Rcv);
  cv::Rodrigues(Rcv, rvec);
  cv::eigen2cv(t, tvec);
  std::vector<int> ransac_inliers;
  const bool ok = cv::solvePnPRansac(obj, img, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, true, 100,
                                     static_cast<float>(thr_norm), 0.99, ransac_inliers, cv::SOLVEPNP_ITERATIVE);
  if (!ok || static_cast<int>(ransac_inliers.size()) < min_points) return false;
  cv::Mat Rm;
  cv::Rodrigues(rvec, Rm);
  Mat3 R;
  Vec3 tt;
  cv::cv2eigen(Rm, R);
  cv::cv2eigen(tvec, tt);
  pose->R_w_c = R.transpose();
  pose->p_c_in_w = -R.transpose() * tt;
  return pose->R_w_c.allFinite() && pose->p_c_in_w.allFinite();
}

}  // namespace

double rotationCompensatedParallaxDeg(const std::vector<Vec3>& a, const std::vector<Vec3>& b, Mat3* R_b_a_out) {
  if (a.empty() || a.size() != b.size()) return 0.0;
  // Kabsch: the rotation minimizing sum |b - R a|^2.
  Mat3 M = Mat3::Zero();
  for (size_t i = 0; i < a.size(); ++i) M += b[i] * a[i].transpose();
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Mat3 R = svd.matrixU() * D * svd.matrixV().transpose();
  std::vector<double> ang;
  ang.reserve(a.size());
  for (size_t i = 0; i < a.size(); ++i) ang.push_back(std::acos(std::min(1.0, (R * a[i]).dot(b[i]))));
  if (R_b_a_out) *R_b_a_out = R;
  return median(ang) * kRadToDeg;
}

bool triangulateLinear(const std::vector<CameraPose>& cams, const std::vector<std::pair<int, Vec2>>& obs,
                       Vec3* X) {
  // Each view: (u e3 - e1)^T R_c_v (X - p) = 0 and (v e3 - e2)^T R_c_v (X - p) = 0.
  Mat3 A = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  for (const auto& o : obs) {
    const CameraPose& c = cams[o.first];
    const Mat3 Rcv = c.R_w_c.transpose();
    const Eigen::RowVector3d r1 = (o.second.x() * Rcv.row(2) - Rcv.row(0)).normalized();
    const Eigen::RowVector3d r2 = (o.second.y() * Rcv.row(2) - Rcv.row(1)).normalized();
    for (const Eigen::RowVector3d& r : {r1, r2}) {
      A += r.transpose() * r;
      b += r.transpose() * (r * c.p_c_in_w);
    }
  }
  Eigen::LDLT<Mat3> ldlt(A);
  *X = ldlt.solve(b);
  if (!X->allFinite()) return false;
  for (const auto& o : obs) {
    const Vec3 Y = cams[o.first].R_w_c.transpose() * (*X - cams[o.first].p_c_in_w);
    if (Y.z() <= 0.0) return false;
  }
  return true;
}

bool solveSfm(const std::vector<FeatureFrame>& kfs, const SfmOptions& opt, SfmResult* out, std::string* why) {
  *out = SfmResult();
  const int n = static_cast<int>(kfs.size());
  const int last = n - 1;
  if (n < 3) {
    if (why) *why = "dynamic init: " + std::to_string(n) + " keyframes < 3";
    return false;
  }
  const TrackMap tracks = collectTracks(kfs);

  // 1. Reference pair: earliest keyframe with enough shared tracks and parallax.
  int best_shared = 0;
  double best_parallax = 0.0;
  int ref = -1;
  std::vector<Vec2> ua_ref, ub_ref;
  for (int l = 0; l < last && ref < 0; ++l) {
    std::vector<Vec2> ua, ub;
    std::vector<Vec3> ba, bb;
    for (const auto& t : tracks) {
      Vec2 a, b;
      if (!pairOf(t.second, l, last, &a, &b)) continue;
      ua.push_back(a);
      ub.push_back(b);
      ba.push_back(bearing(a));
      bb.push_back(bearing(b));
    }
    const int shared = static_cast<int>(ua.size());
    best_shared = std::max(best_shared, shared);
    if (shared < opt.min_tracks) continue;
    const double par = rotationCompensatedParallaxDeg(ba, bb);
    best_parallax = std::max(best_parallax, par);
    if (par < opt.min_parallax_deg) continue;
    ref = l;
    out->parallax_deg = par;
    out->pair_tracks = shared;
    ua_ref.swap(ua);
    ub_ref.swap(ub);
  }
  if (ref < 0) {
    if (why) {
      if (best_shared < opt.min_tracks)
        *why = "dynamic init: tracks " + std::to_string(best_shared) + " < " + std::to_string(opt.min_tracks) +
               " shared with the last keyframe";
      else
        *why = fmt("dynamic init: parallax %.2f° < %.2f°", best_parallax, opt.min_parallax_deg);
    }
    return false;
  }
  out->reference = ref;

  // 2. Essential matrix l -> last (OpenCV: x_last^T E x_l = 0, X_last = R X_l + t).
  std::vector<cv::Point2d> pa, pb;
  for (size_t i = 0; i < ua_ref.size(); ++i) {
    pa.emplace_back(ua_ref[i].x(), ua_ref[i].y());
    pb.emplace_back(ub_ref[i].x(), ub_ref[i].y());
  }
  const double thr = opt.ransac_threshold_px / opt.focal_px;
  cv::Mat mask;
  cv::Mat E = cv::findEssentialMat(pa, pb, 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.999, thr, mask);
  if (E.rows != 3 || E.cols != 3) {
    if (why) *why = "dynamic init: essential matrix failed";
    return false;
  }
  cv::Mat Rcv, tcv;
  const int good = cv::recoverPose(E, pa, pb, Rcv, tcv, 1.0, cv::Point2d(0, 0), mask);
  if (good < opt.min_tracks / 2) {
    if (why) *why = "dynamic init: essential matrix inliers " + std::to_string(good) + " < " +
                    std::to_string(opt.min_tracks / 2);
    return false;
  }
  Mat3 R_last_l;
  Vec3 t_last;
  cv::cv2eigen(Rcv, R_last_l);
  cv::cv2eigen(tcv, t_last);
  out->cams.assign(n, CameraPose());
  std::vector<char> posed(n, 0);
  posed[ref] = 1;
  out->cams[last].R_w_c = R_last_l.transpose();
  out->cams[last].p_c_in_w = -R_last_l.transpose() * t_last.normalized();
  posed[last] = 1;

  // 3. Triangulate, then PnP outward from the pair.
  std::unordered_map<std::uint64_t, Vec3> points;
  auto triangulateNew = [&]() {
    for (const auto& t : tracks) {
      if (points.count(t.first)) continue;
      std::vector<std::pair<int, Vec2>> obs;
      for (const auto& o : t.second)
        if (posed[o.first]) obs.push_back(o);
      if (obs.size() < 2 || maxRayAngleDeg(out->cams, obs, posed) < opt.min_triangulation_deg) continue;
      Vec3 X;
      if (triangulateLinear(out->cams, obs, &X)) points[t.first] = X;
    }
  };
  triangulateNew();
  std::vector<int> order;
  for (int k = ref + 1; k < last; ++k) order.push_back(k);
  for (int k = ref - 1; k >= 0; --k) order.push_back(k);
  for (int k : order) {
    std::vector<Vec3> X;
    std::vector<Vec2> uv;
    for (const FeatureObservation& o : kfs[k].features) {
      auto it = points.find(o.id);
      if (it == points.end()) continue;
      X.push_back(it->second);
      uv.push_back(o.uv_norm);
    }
    out->cams[k] = out->cams[k > ref ? k - 1 : k + 1];
    if (!solvePnp(X, uv, thr, opt.min_pnp_points, &out->cams[k])) {
      if (why) *why = "dynamic init: PnP failed for keyframe " + std::to_string(k) + " (" +
                      std::to_string(X.size()) + " points)";
      return false;
    }
    posed[k] = 1;
    triangulateNew();
  }
  // Re-triangulate with every view now that all poses are known.
  points.clear();
  triangulateNew();

  // Landmarks in anchor / inverse-depth form.
  for (const auto& t : tracks) {
    auto it = points.find(t.first);
    if (it == points.end()) continue;
    SfmLandmark l;
    l.id = t.first;
    l.anchor = t.second.front().first;
    l.uv_anchor = t.second.front().second;
    const CameraPose& a = out->cams[l.anchor];
    const double z = (a.R_w_c.transpose() * (it->second - a.p_c_in_w)).z();
    if (z <= 0.0) continue;
    l.rho = 1.0 / z;
    l.obs.assign(t.second.begin() + 1, t.second.end());
    out->landmarks.push_back(l);
  }

  // 4. Bundle adjustment.
  BundleAdjustment ba(out, opt);
  LmOptions lo;
  lo.max_iterations = opt.ba_iterations;
  out->ba_iterations = solveLm(&ba, lo).iterations;
  ba.stats(&out->reproj_rms_px, &out->reproj_max_px, &out->observations);
  return true;
}

}  // namespace init
}  // namespace mono_msckf
