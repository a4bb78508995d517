#include "mono_msckf/core/init/window_optimizer.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace mono_msckf {
namespace init {

namespace {

// State plus an error [dtheta (world, left), dv, dp, dbg, dba].
ImuState boxPlus(const ImuState& s, const Vec15& d) { return applyImuError(s, d); }

// Upper Cholesky factor U of the information (U^T U = Sigma^-1): whitened r = U r.
Mat15 sqrtInformation(const ImuPreintegration& p) {
  Mat15 C = Mat15::Zero();
  C.topLeftCorner<9, 9>() = p.covariance();
  C.bottomRightCorner<6, 6>() = p.biasWalkCovariance();
  C.diagonal().array() += 1e-14;  // keeps a noiseless simulation invertible
  const Mat15 info = C.inverse();
  Eigen::LLT<Mat15> llt(0.5 * (info + info.transpose()));
  return llt.matrixU();
}

class WindowProblem : public LmProblem {
 public:
  WindowProblem(const Extrinsics& ex, const std::vector<ImuPreintegration>& pre, const WindowOptimizerOptions& o,
                std::vector<ImuState>* states, std::vector<SfmLandmark>* lms)
      : pre_(pre), o_(o), x_(states), lm_(lms) {
    R_b_c_ = ex.q_b_c.toRotationMatrix();
    p_c_in_b_ = ex.p_c_in_b;
    n_ = static_cast<int>(states->size());
    dim_ = 15 * n_ + static_cast<int>(lms->size());
    for (const ImuPreintegration& p : pre) sqrt_info_.push_back(sqrtInformation(p));
    gauge_R_ = states->back().q_w_b.toRotationMatrix();
    gauge_p_ = states->back().p_b_in_w;
    inv_sigma_ = o.focal_px / o.pixel_noise_px;
  }
  int dim() const override { return dim_; }
  int diagonalTail() const override { return static_cast<int>(lm_->size()); }
  double linearize(Eigen::MatrixXd* H, Eigen::VectorXd* g) override { return evaluate(H, g); }
  double cost() const override { return const_cast<WindowProblem*>(this)->evaluate(nullptr, nullptr); }
  void saveState() override {
    saved_x_ = *x_;
    saved_rho_.clear();
    for (const auto& l : *lm_) saved_rho_.push_back(l.rho);
  }
  void restoreState() override {
    *x_ = saved_x_;
    for (size_t j = 0; j < saved_rho_.size(); ++j) (*lm_)[j].rho = saved_rho_[j];
  }
  void plus(const Eigen::VectorXd& dx) override {
    for (int k = 0; k < n_; ++k) (*x_)[k] = boxPlus((*x_)[k], dx.segment<15>(15 * k));
    for (size_t j = 0; j < lm_->size(); ++j) {
      double r = (*lm_)[j].rho + dx(15 * n_ + static_cast<int>(j));
      if (r <= 1e-6) r = 0.5 * (*lm_)[j].rho;
      (*lm_)[j].rho = r;
    }
  }

  void reprojStats(double* rms, double* mx, int* cnt) const {
    double ss = 0.0;
    *mx = 0.0;
    *cnt = 0;
    const std::vector<CameraPose> cams = cameras();
    for (const SfmLandmark& l : *lm_)
      for (const auto& ob : l.obs) {
        InvDepthReprojection rp;
        if (!reprojectInvDepth(cams[l.anchor], l.uv_anchor, l.rho, cams[ob.first], ob.second, &rp, false)) continue;
        const double e = rp.r.norm() * o_.focal_px;
        ss += e * e;
        *mx = std::max(*mx, e);
        ++*cnt;
      }
    *rms = *cnt ? std::sqrt(ss / *cnt) : 0.0;
  }
  double imuChi2PerDof() const {
    double c = 0.0;
    for (int k = 0; k + 1 < n_; ++k)
      c += (sqrt_info_[k] * preintegrationResidual(pre_[k], (*x_)[k], (*x_)[k + 1], o_.gravity_in_w)).squaredNorm();
    return c / std::max(1, 15 * (n_ - 1));
  }

 private:
  std::vector<CameraPose> cameras() const {
    std::vector<CameraPose> c;
    for (const ImuState& s : *x_) c.push_back(cameraFromBody(s.q_w_b.toRotationMatrix(), s.p_b_in_w, R_b_c_, p_c_in_b_));
    return c;
  }

  double evaluate(Eigen::MatrixXd* H, Eigen::VectorXd* g) {
    double cost = 0.0;
    cost += imuFactors(H, g);
    cost += visualFactors(H, g);
    cost += priors(H, g);
    return cost;
  }

  double imuFactors(Eigen::MatrixXd* H, Eigen::VectorXd* g) {
    double cost = 0.0;
    for (int k = 0; k + 1 < n_; ++k) {
      const ImuState& a = (*x_)[k];
      const ImuState& b = (*x_)[k + 1];
      const Vec15 r = sqrt_info_[k] * preintegrationResidual(pre_[k], a, b, o_.gravity_in_w);
      cost += 0.5 * r.squaredNorm();
      if (!H) continue;
      // Central differences on the manifold: 30 evaluations of a cheap residual per interval,
      // and no hand-derived Jacobian to get wrong (the factor count is small).
      Eigen::Matrix<double, 15, 30> J;
      const double h = 1e-6;
      for (int c = 0; c < 30; ++c) {
        Vec15 d = Vec15::Zero();
        d(c % 15) = h;
        const bool on_a = c < 15;
        const Vec15 rp = sqrt_info_[k] * preintegrationResidual(pre_[k], on_a ? boxPlus(a, d) : a,
                                                                on_a ? b : boxPlus(b, d), o_.gravity_in_w);
        const Vec15 rm = sqrt_info_[k] * preintegrationResidual(pre_[k], on_a ? boxPlus(a, -d) : a,
                                                                on_a ? b : boxPlus(b, -d), o_.gravity_in_w);
        J.col(c) = (rp - rm) / (2.0 * h);
      }
      const int cols[2] = {15 * k, 15 * (k + 1)};
      const int widths[2] = {15, 15};
      accumulateNormal<2>(J, r, cols, widths, H, g);
    }
    return cost;
  }

  double visualFactors(Eigen::MatrixXd* H, Eigen::VectorXd* g) {
    double cost = 0.0;
    const std::vector<CameraPose> cams = cameras();
    const double k_huber = o_.huber_px / o_.pixel_noise_px;
    Eigen::Matrix<double, 2, 13> J;
    for (size_t j = 0; j < lm_->size(); ++j) {
      const SfmLandmark& l = (*lm_)[j];
      const int a = l.anchor;
      const Eigen::Matrix<double, 6, 6> Ma = cameraWrtBody((*x_)[a].q_w_b.toRotationMatrix(), p_c_in_b_);
      for (const auto& ob : l.obs) {
        const int t = ob.first;
        InvDepthReprojection rp;
        if (!reprojectInvDepth(cams[a], l.uv_anchor, l.rho, cams[t], ob.second, &rp, H != nullptr)) {
          cost += 2.0 * k_huber * k_huber;
          continue;
        }
        const Vec2 r = rp.r * inv_sigma_;
        const double e = r.norm();
        const double w = e <= k_huber ? 1.0 : k_huber / e;
        cost += e <= k_huber ? 0.5 * e * e : k_huber * (e - 0.5 * k_huber);
        if (!H) continue;
        const double sw = std::sqrt(w) * inv_sigma_;
        const Eigen::Matrix<double, 6, 6> Mt = cameraWrtBody((*x_)[t].q_w_b.toRotationMatrix(), p_c_in_b_);
        const Eigen::Matrix<double, 2, 6> Ja = rp.J_anchor * Ma * sw;
        const Eigen::Matrix<double, 2, 6> Jt = rp.J_target * Mt * sw;
        J.leftCols<3>() = Ja.leftCols<3>();
        J.middleCols<3>(3) = Ja.rightCols<3>();
        J.middleCols<3>(6) = Jt.leftCols<3>();
        J.middleCols<3>(9) = Jt.rightCols<3>();
        J.col(12) = rp.J_rho * sw;
        const Eigen::Vector2d rw = rp.r * sw;
        const int cols[5] = {15 * a + kErrTheta, 15 * a + kErrPos, 15 * t + kErrTheta, 15 * t + kErrPos,
                             15 * n_ + static_cast<int>(j)};
        const int widths[5] = {3, 3, 3, 3, 1};
        accumulateNormal<5>(J, rw, cols, widths, H, g);
      }
    }
    return cost;
  }

  // Gauge at the last keyframe and bias priors at the first; all linear in the error state.
  double priors(Eigen::MatrixXd* H, Eigen::VectorXd* g) {
    double cost = 0.0;
    auto add = [&](const Eigen::VectorXd& r, const Eigen::MatrixXd& J, int col) {
      cost += 0.5 * r.squaredNorm();
      if (!H) return;
      const int cols[1] = {col};
      const int widths[1] = {static_cast<int>(J.cols())};
      accumulateNormal<1>(J, r, cols, widths, H, g);
    };
    const ImuState& last = x_->back();
    const int cl = 15 * (n_ - 1);
    add((last.p_b_in_w - gauge_p_) / o_.gauge_pos_std_m, Mat3::Identity() / o_.gauge_pos_std_m, cl + kErrPos);
    Eigen::VectorXd ryaw(1);
    ryaw(0) = logSO3(last.q_w_b.toRotationMatrix() * gauge_R_.transpose()).z() / o_.gauge_yaw_std_rad;
    Eigen::MatrixXd Jyaw = Eigen::RowVector3d(0.0, 0.0, 1.0 / o_.gauge_yaw_std_rad);
    add(ryaw, Jyaw, cl + kErrTheta);
    const ImuState& first = x_->front();
    add(first.bg_rad_s / o_.bg_prior_std_rad_s, Mat3::Identity() / o_.bg_prior_std_rad_s, kErrBg);
    add(first.ba_m_s2 / o_.ba_prior_std_m_s2, Mat3::Identity() / o_.ba_prior_std_m_s2, kErrBa);
    return cost;
  }

  const std::vector<ImuPreintegration>& pre_;
  WindowOptimizerOptions o_;
  std::vector<ImuState>* x_;
  std::vector<SfmLandmark>* lm_;
  Mat3 R_b_c_;
  Vec3 p_c_in_b_;
  int n_ = 0, dim_ = 0;
  std::vector<Mat15> sqrt_info_;
  Mat3 gauge_R_;
  Vec3 gauge_p_;
  double inv_sigma_ = 1.0;
  std::vector<ImuState> saved_x_;
  std::vector<double> saved_rho_;
};

}  // namespace

Vec15 preintegrationResidual(const ImuPreintegration& p, const ImuState& s_i, const ImuState& s_j,
                             const Vec3& g) {
  const Mat3 R_w_bi = s_i.q_w_b.toRotationMatrix();
  const Mat3 R_w_bj = s_j.q_w_b.toRotationMatrix();
  const double dt = p.dt();
  Vec15 r;
  r.segment<3>(0) = logSO3(p.correctedDR(s_i.bg_rad_s).transpose() * R_w_bi.transpose() * R_w_bj);
  r.segment<3>(3) = R_w_bi.transpose() * (s_j.v_b_in_w - s_i.v_b_in_w - g * dt) -
                    p.correctedDv(s_i.bg_rad_s, s_i.ba_m_s2);
  r.segment<3>(6) = R_w_bi.transpose() * (s_j.p_b_in_w - s_i.p_b_in_w - s_i.v_b_in_w * dt - 0.5 * g * dt * dt) -
                    p.correctedDp(s_i.bg_rad_s, s_i.ba_m_s2);
  r.segment<3>(9) = s_j.bg_rad_s - s_i.bg_rad_s;
  r.segment<3>(12) = s_j.ba_m_s2 - s_i.ba_m_s2;
  return r;
}

bool optimizeWindow(const Extrinsics& ex, const std::vector<ImuPreintegration>& pre,
                    const WindowOptimizerOptions& opt, std::vector<ImuState>* states,
                    std::vector<SfmLandmark>* landmarks, WindowOptimizerResult* out, std::string* why) {
  WindowProblem problem(ex, pre, opt, states, landmarks);
  LmOptions lo;
  lo.max_iterations = opt.max_iterations;
  out->lm = solveLm(&problem, lo);
  problem.reprojStats(&out->reproj_rms_px, &out->reproj_max_px, &out->observations);
  out->imu_chi2_per_dof = problem.imuChi2PerDof();
  const int n_kf = static_cast<int>(states->size());
  const int cl = 15 * (n_kf - 1);
  // Rows and columns of the pose-state block wanted: the last keyframe's 15, then (window
  // covariance) dtheta and dp of every other keyframe.
  std::vector<int> want;
  for (int i = 0; i < 15; ++i) want.push_back(cl + i);
  if (opt.window_covariance)
    for (int k = 0; k + 1 < n_kf; ++k)
      for (int off : {kErrTheta, kErrPos})
        for (int i = 0; i < 3; ++i) want.push_back(15 * k + off + i);
  // The landmarks whose information the covariance carries: all, or (window covariance) those the
  // filter will not see again.
  std::vector<SfmLandmark> kept;
  if (opt.window_covariance) {
    for (const SfmLandmark& l : *landmarks) {
      bool in_last = l.anchor == n_kf - 1;
      for (const auto& ob : l.obs) in_last = in_last || ob.first == n_kf - 1;
      if (!in_last) kept.push_back(l);
    }
  }
  std::vector<ImuState> x = *states;
  WindowProblem info_problem(ex, pre, opt, &x, opt.window_covariance ? &kept : landmarks);
  const int n = info_problem.dim();
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  info_problem.linearize(&H, &g);
  // Landmarks eliminated (Schur), then the wanted columns of the pose-state block's inverse.
  const Eigen::MatrixXd S = schurReduce(H, info_problem.diagonalTail());
  Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
  const int w = static_cast<int>(want.size());
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(S.rows(), w);
  for (int j = 0; j < w; ++j) E(want[j], j) = 1.0;
  const Eigen::MatrixXd X = ldlt.solve(E);
  if (ldlt.info() != Eigen::Success || !X.allFinite()) {
    if (why) *why = "dynamic init: window information not invertible";
    return false;
  }
  Eigen::MatrixXd P(w, w);
  for (int i = 0; i < w; ++i) P.row(i) = X.row(want[i]);
  P = 0.5 * (P + P.transpose());
  out->P_last = P.topLeftCorner<15, 15>();
  if (opt.window_covariance) out->P_window = P;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P);
  if (es.eigenvalues().minCoeff() <= 0.0) {
    if (why) *why = "dynamic init: window covariance not positive definite";
    return false;
  }
  return true;
}

}  // namespace init
}  // namespace mono_msckf
