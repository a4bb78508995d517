#include "mono_msckf/core/init/vi_alignment.h"

#include <cmath>
#include <cstdio>

#include <Eigen/Cholesky>

namespace mono_msckf {
namespace init {

namespace {

std::string fmt(const char* f, double a, double b, double c = 0.0) {
  char buf[200];
  std::snprintf(buf, sizeof(buf), f, a, b, c);
  return buf;
}

// Two unit vectors orthogonal to g (the tangent plane of the gravity sphere).
Eigen::Matrix<double, 3, 2> tangentBasis(const Vec3& g) {
  const Vec3 n = g.normalized();
  const Vec3 helper = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 b1 = (helper - n * n.dot(helper)).normalized();
  Eigen::Matrix<double, 3, 2> B;
  B.col(0) = b1;
  B.col(1) = n.cross(b1);
  return B;
}

// Rows of the alignment, 6 per interval ([dp; dv] equations), with their weights. Columns:
// v_0..v_N (3 each), then gravity (3 columns, or 2 tangent columns when B is given, the fixed
// part g_fixed moved to the right-hand side), then the scale.
void buildSystem(const std::vector<Mat3>& R, const std::vector<Vec3>& pc, const Vec3& p_c_in_b,
                 const std::vector<ImuPreintegration>& pre, const AlignmentOptions& opt,
                 const Eigen::Matrix<double, 3, 2>* B, const Vec3& g_fixed, Eigen::MatrixXd* A_all,
                 Eigen::VectorXd* y_all, Eigen::MatrixXd* W_all) {
  const int n = static_cast<int>(R.size());
  const int ng = B ? 2 : 3;
  const int cols = 3 * n + ng + 1;
  const int rows = 6 * (n - 1);
  A_all->setZero(rows, cols);
  y_all->setZero(rows);
  W_all->setZero(rows, rows);
  const int cg = 3 * n, cs = 3 * n + ng;
  for (int k = 0; k + 1 < n; ++k) {
    const double dt = pre[k].dt();
    Eigen::Matrix<double, 6, Eigen::Dynamic> A = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, cols);
    Eigen::Matrix<double, 6, 1> y;
    Eigen::Matrix<double, 6, 3> Cg;  // coefficient of g
    Cg.topRows<3>() = -0.5 * dt * dt * Mat3::Identity();
    Cg.bottomRows<3>() = -dt * Mat3::Identity();
    A.block<3, 3>(0, 3 * k) = -dt * Mat3::Identity();
    A.block<3, 1>(0, cs) = pc[k + 1] - pc[k];
    A.block<3, 3>(3, 3 * k) = -Mat3::Identity();
    A.block<3, 3>(3, 3 * (k + 1)) = Mat3::Identity();
    y.head<3>() = R[k] * pre[k].dp() + (R[k + 1] - R[k]) * p_c_in_b;
    y.tail<3>() = R[k] * pre[k].dv();
    if (B) {
      A.middleCols(cg, 2) = Cg * (*B);
      y -= Cg * g_fixed;
    } else {
      A.middleCols(cg, 3) = Cg;
    }
    // Weights: pre-integration noise rotated into v, plus the unmodelled accelerometer bias and
    // the SfM position error.
    Eigen::Matrix<double, 6, 6> C;
    const Mat9& P = pre[k].covariance();  // [dtheta, dv, dp]
    C.block<3, 3>(0, 0) = R[k] * P.block<3, 3>(6, 6) * R[k].transpose();
    C.block<3, 3>(0, 3) = R[k] * P.block<3, 3>(6, 3) * R[k].transpose();
    C.block<3, 3>(3, 0) = C.block<3, 3>(0, 3).transpose();
    C.block<3, 3>(3, 3) = R[k] * P.block<3, 3>(3, 3) * R[k].transpose();
    const double sa = opt.unmodeled_accel_std_m_s2;
    C.block<3, 3>(0, 0) += Mat3::Identity() * (std::pow(0.5 * sa * dt * dt, 2) + 2.0 * std::pow(opt.sfm_position_std, 2));
    C.block<3, 3>(3, 3) += Mat3::Identity() * std::pow(sa * dt, 2);
    A_all->middleRows(6 * k, 6) = A;
    y_all->segment<6>(6 * k) = y;
    W_all->block<6, 6>(6 * k, 6 * k) = C.inverse();
  }
}

// Weighted least squares; covariance of the unknowns scaled by the residual chi-square per dof
// (when above 1), so the scale std is honest when the weights are optimistic.
bool solveWeighted(const Eigen::MatrixXd& A, const Eigen::VectorXd& y, const Eigen::MatrixXd& W,
                   Eigen::VectorXd* x, Eigen::MatrixXd* cov, double* chi2_dof) {
  const Eigen::MatrixXd H = A.transpose() * W * A;
  const Eigen::VectorXd b = A.transpose() * W * y;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
  if (ldlt.info() != Eigen::Success) return false;
  *x = ldlt.solve(b);
  const Eigen::VectorXd r = A * (*x) - y;
  const int dof = std::max<int>(1, static_cast<int>(A.rows() - A.cols()));
  *chi2_dof = r.dot(W * r) / dof;
  *cov = ldlt.solve(Eigen::MatrixXd::Identity(H.rows(), H.cols())) * std::max(1.0, *chi2_dof);
  return x->allFinite() && cov->allFinite();
}

}  // namespace

bool estimateGyroBias(const std::vector<Mat3>& R_v_b, std::vector<ImuPreintegration>* pre,
                      const AlignmentOptions& opt, AlignmentResult* out, std::string* why) {
  // Log(dR(bg)^T R_vis) ~ Log(dR^T R_vis) - J_bg (bg - bg_lin) (right perturbation of dR).
  Mat3 H = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  const Vec3 bg_lin = pre->front().bgLin();
  for (size_t k = 0; k + 1 < R_v_b.size(); ++k) {
    const ImuPreintegration& p = (*pre)[k];
    const Mat3 R_vis = R_v_b[k].transpose() * R_v_b[k + 1];
    const Vec3 e = logSO3(p.dR().transpose() * R_vis);
    H += p.dR_dbg().transpose() * p.dR_dbg();
    b += p.dR_dbg().transpose() * e;
  }
  const Vec3 dbg = H.ldlt().solve(b);
  out->bg_rad_s = bg_lin + dbg;
  if (!out->bg_rad_s.allFinite() || out->bg_rad_s.norm() > opt.max_gyro_bias_rad_s) {
    if (why) *why = fmt("dynamic init: gyro bias %.3f rad/s > %.3f rad/s", out->bg_rad_s.norm(), opt.max_gyro_bias_rad_s);
    return false;
  }
  double ss = 0.0;
  for (size_t k = 0; k + 1 < R_v_b.size(); ++k) {
    ImuPreintegration& p = (*pre)[k];
    p.repropagate(out->bg_rad_s, p.baLin());
    const Vec3 e = logSO3(p.dR().transpose() * R_v_b[k].transpose() * R_v_b[k + 1]);
    ss += e.squaredNorm();
  }
  out->rotation_residual_deg = std::sqrt(ss / std::max<size_t>(1, R_v_b.size() - 1)) * 180.0 / M_PI;
  if (out->rotation_residual_deg > opt.max_rotation_residual_deg) {
    if (why) *why = fmt("dynamic init: camera vs gyro rotation residual %.2f° > %.2f°", out->rotation_residual_deg,
                        opt.max_rotation_residual_deg);
    return false;
  }
  return true;
}

bool alignVelocityGravityScale(const std::vector<Mat3>& R_v_b, const std::vector<Vec3>& pc_in_v,
                               const Vec3& p_c_in_b, const std::vector<ImuPreintegration>& pre,
                               const AlignmentOptions& opt, AlignmentResult* out, std::string* why) {
  const int n = static_cast<int>(R_v_b.size());
  const double G = opt.gravity_norm_m_s2;
  Eigen::MatrixXd A, W, cov;
  Eigen::VectorXd y, x;
  double chi2 = 0.0;
  // Unconstrained gravity first: its norm checks the whole chain (extrinsics, time offset, SfM).
  buildSystem(R_v_b, pc_in_v, p_c_in_b, pre, opt, nullptr, Vec3::Zero(), &A, &y, &W);
  if (!solveWeighted(A, y, W, &x, &cov, &chi2)) {
    if (why) *why = "dynamic init: alignment least squares failed";
    return false;
  }
  out->g_in_v_unconstrained = x.segment<3>(3 * n);
  const double s0 = x(3 * n + 3);
  // Excitation first: when the scale is not observable its value (and sign) mean nothing.
  const double s0_rel_std = std::sqrt(cov(3 * n + 3, 3 * n + 3)) / std::max(std::abs(s0), 1e-12);
  if (!(s0_rel_std <= opt.max_scale_rel_std)) {
    out->scale = s0;
    out->scale_rel_std = s0_rel_std;
    if (why) *why = fmt("dynamic init: scale unobservable (std %.1f%% > %.1f%%): too little acceleration",
                        std::min(1e4, 100.0 * s0_rel_std), 100.0 * opt.max_scale_rel_std);
    return false;
  }
  if (!(s0 > 0.0)) {
    if (why) *why = fmt("dynamic init: scale %.3f <= 0", s0, 0.0);
    return false;
  }
  const double gnorm = out->g_in_v_unconstrained.norm();
  if (std::abs(gnorm - G) > opt.gravity_norm_tolerance_m_s2) {
    if (why) *why = fmt("dynamic init: gravity norm %.2f m/s² vs %.2f (tolerance %.2f)", gnorm, G,
                        opt.gravity_norm_tolerance_m_s2);
    return false;
  }
  // Refinement on the sphere.
  Vec3 g_dir = out->g_in_v_unconstrained.normalized();
  for (int it = 0; it < opt.gravity_refine_iterations; ++it) {
    const Eigen::Matrix<double, 3, 2> B = tangentBasis(g_dir);
    buildSystem(R_v_b, pc_in_v, p_c_in_b, pre, opt, &B, G * g_dir, &A, &y, &W);
    if (!solveWeighted(A, y, W, &x, &cov, &chi2)) {
      if (why) *why = "dynamic init: gravity refinement failed";
      return false;
    }
    g_dir = (G * g_dir + B * x.segment<2>(3 * n)).normalized();
  }
  out->g_in_v = G * g_dir;
  out->scale = x(3 * n + 2);
  out->scale_rel_std = std::sqrt(cov(3 * n + 2, 3 * n + 2)) / std::abs(out->scale);
  out->residual_chi2_per_dof = chi2;
  out->v_b_in_v.resize(n);
  for (int k = 0; k < n; ++k) out->v_b_in_v[k] = x.segment<3>(3 * k);
  if (!(out->scale > 0.0)) {
    if (why) *why = fmt("dynamic init: scale %.3f <= 0", out->scale, 0.0);
    return false;
  }
  if (out->scale_rel_std > opt.max_scale_rel_std) {
    if (why) *why = fmt("dynamic init: scale unobservable (std %.1f%% > %.1f%%): too little acceleration",
                        100.0 * out->scale_rel_std, 100.0 * opt.max_scale_rel_std);
    return false;
  }
  return true;
}

}  // namespace init
}  // namespace mono_msckf
