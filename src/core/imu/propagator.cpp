#include "mono_msckf/core/imu/propagator.h"

#include <cassert>
#include <cmath>
#include <sstream>

namespace mono_msckf {

namespace {

// Polynomial (in s = (tau - t_k) / dt, s in [0, 1]) of the relative rotation R_{b_k b_tau}:
// Exp(s phi) = sum_i A_i s^i with A_0 = I, A_1 = K, A_2 = K^2/2, A_3 = K^3/6, K = [phi x].
constexpr int kRotTerms = 4;
// Specific force in b_k: u(s) = Exp(s phi) (a_k + s (a_{k+1} - a_k)) = sum_n u_n s^n.
constexpr int kForceTerms = kRotTerms + 1;

struct StepModel {
  Mat3 A[kRotTerms];
  Vec3 u[kForceTerms];
};

StepModel buildModel(const Vec3& phi, const Vec3& a0, const Vec3& a1) {
  StepModel m;
  const Mat3 K = skew(phi);
  m.A[0].setIdentity();
  m.A[1] = K;
  m.A[2] = 0.5 * K * K;
  m.A[3] = (1.0 / 3.0) * K * m.A[2];
  const Vec3 da = a1 - a0;
  for (int n = 0; n < kForceTerms; ++n) m.u[n].setZero();
  for (int i = 0; i < kRotTerms; ++i) {
    m.u[i] += m.A[i] * a0;
    m.u[i + 1] += m.A[i] * da;
  }
  return m;
}

// int_0^1 s^n ds and int_0^1 (1 - s) s^n ds.
inline double integral1(int n) { return 1.0 / (n + 1); }
inline double integral2(int n) { return 1.0 / ((n + 1) * (n + 2)); }

// Blocks of eq. 38-47 that are integrals of the rotation model, solved on the polynomials.
void closedFormBlocks(const StepModel& m, const Mat3& R_w_bk, double dt, Mat15* Phi) {
  Mat3 intR = Mat3::Zero();    // int_0^1 R_{bk b(s)} ds          (= left Jacobian of phi)
  Mat3 int2R = Mat3::Zero();   // int_0^1 (1-s) R_{bk b(s)} ds
  for (int i = 0; i < kRotTerms; ++i) {
    intR += integral1(i) * m.A[i];
    int2R += integral2(i) * m.A[i];
  }
  Phi->block<3, 3>(kErrTheta, kErrBg) = -R_w_bk * intR * dt;   // eq. 38
  Phi->block<3, 3>(kErrVel, kErrBa) = -R_w_bk * intR * dt;     // eq. 42
  Phi->block<3, 3>(kErrPos, kErrBa) = -R_w_bk * int2R * dt * dt;  // eq. 47

  // eq. 41 and 46: a gyro-bias error tilts the body by -R_w_bk M(s) dbg at time s, with
  // M(s) = dt int_0^s R_{bk b(m)} dm = dt sum_i A_i s^(i+1)/(i+1); the tilt rotates the
  // world specific force f(s) = R_w_bk u(s), which feeds v and p.
  Mat3 Phi_v_bg = Mat3::Zero();
  Mat3 Phi_p_bg = Mat3::Zero();
  Mat3 N[kRotTerms];  // coefficient of s^(i+1) of R_w_bk M(s) / dt
  for (int i = 0; i < kRotTerms; ++i) N[i] = R_w_bk * m.A[i] * integral1(i);
  for (int n = 0; n < kForceTerms; ++n) {
    const Mat3 F = skew(R_w_bk * m.u[n]);
    for (int i = 0; i < kRotTerms; ++i) {
      const int deg = n + i + 1;
      if (deg > 5) continue;  // terms beyond |phi|^4 are below double precision here
      const Mat3 FN = F * N[i];
      Phi_v_bg += integral1(deg) * FN;
      Phi_p_bg += integral2(deg) * FN;
    }
  }
  Phi->block<3, 3>(kErrVel, kErrBg) = Phi_v_bg * dt * dt;
  Phi->block<3, 3>(kErrPos, kErrBg) = Phi_p_bg * dt * dt * dt;
}

// The same blocks exactly as printed in eq. 69 of the paper.
void paperEq69Blocks(const Vec3& phi, const Mat3& R_w_bk, const ImuState& s0, const ImuState& s1,
                     const Vec3& g, double dt, Mat15* Phi) {
  const Mat3 K = skew(phi);
  const Mat3 I = Mat3::Identity();
  const double dt2 = dt * dt, dt3 = dt2 * dt;
  const Vec3& p0 = s0.p_b_in_w;
  const Vec3& p1 = s1.p_b_in_w;
  const Vec3& v1 = s1.v_b_in_w;
  Phi->block<3, 3>(kErrTheta, kErrBg) = -R_w_bk * (dt * I + 0.5 * dt * K);
  Phi->block<3, 3>(kErrVel, kErrBg) =
      skew(-p1 + p0 + v1 * dt - 0.5 * g * dt2) * R_w_bk +
      skew(-0.5 * p1 + 0.5 * p0 + 0.5 * v1 * dt - g * dt2 / 6.0) * R_w_bk * K;
  Phi->block<3, 3>(kErrVel, kErrBa) = -R_w_bk * (dt * I + 0.5 * dt * K);
  Phi->block<3, 3>(kErrPos, kErrBg) = skew(-g * dt3 / 6.0) * R_w_bk +
                                      skew(0.25 * p1 * dt - 0.25 * p0 * dt - g * dt3 / 24.0) * R_w_bk * K;
  Phi->block<3, 3>(kErrPos, kErrBa) = -R_w_bk * dt2 * (3.0 * I + K) / 6.0;
}

// I + F dt with F of eq. 30 evaluated at t_k.
void firstOrderBlocks(const Mat3& R_w_bk, const Vec3& a0, double dt, Mat15* Phi) {
  Phi->block<3, 3>(kErrTheta, kErrBg) = -R_w_bk * dt;
  Phi->block<3, 3>(kErrVel, kErrTheta) = -skew(R_w_bk * a0) * dt;
  Phi->block<3, 3>(kErrVel, kErrBa) = -R_w_bk * dt;
  Phi->block<3, 3>(kErrPos, kErrVel) = Mat3::Identity() * dt;
}

}  // namespace

const char* toString(StepStatus status) {
  switch (status) {
    case StepStatus::kOk: return "ok";
    case StepStatus::kBridgedLongStep: return "long IMU step bridged (dropped samples?)";
    case StepStatus::kNonFiniteSample: return "non-finite IMU sample refused";
    case StepStatus::kNonPositiveDt: return "IMU timestamp not increasing (duplicate or backwards): refused";
    case StepStatus::kGapTooLong: return "IMU gap longer than max_dt_s: refused";
    case StepStatus::kNonFiniteState: return "non-finite IMU state: refused";
  }
  return "unknown";
}

const OptionList<PropagatorOptions>& propagatorOptionList() {
  using O = PropagatorOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    // World z points up: the magnitude is configured, the direction is the convention.
    l.addComputed<double>(
         "gravity_m_s2", [](const O& o) { return o.gravity_in_w.allFinite() ? o.gravity_in_w.norm() : NAN; },
         [](O* o, const double& g) { o->gravity_in_w = Vec3(0.0, 0.0, -g); }, checks::within(1.0, 20.0), "m/s^2",
         "gravity magnitude; world z points up")
        .addEnum<TransitionModel>("transition_model", &O::model,
                                  {{"closed_form", TransitionModel::kClosedForm},
                                   {"paper_eq69", TransitionModel::kPaperEq69},
                                   {"first_order", TransitionModel::kFirstOrder}},
                                  "error-state transition Phi: the closed form (default), the paper's printed "
                                  "eq. 69, or I + F dt")
        .add("imu_warn_dt_s", &O::warn_dt_s, checks::positive<double>(), "s",
             "an IMU step longer than this is bridged with a warning (dropped samples)")
        .add("imu_max_dt_s", &O::max_dt_s, checks::positive<double>(), "s",
             "an IMU step longer than this is a gap: refused, the state left untouched")
        .add("imu_gap_gyro_std_rad_s", &O::gap_gyro_std_rad_s, checks::interval(0.0, false, 10.0, true), "rad/s",
             "across a bridged step, the unmeasured rate's deviation from the straight line (1 sigma); "
             "without it a 0.3 s gap left the filter overconfident and the ATE 6x worse")
        .add("imu_gap_accel_std_m_s2", &O::gap_accel_std_m_s2, checks::interval(0.0, false, 100.0, true), "m/s^2",
             "across a bridged step, the unmeasured specific force's deviation (1 sigma)")
        .rule("imu_max_dt_s >= imu_warn_dt_s", [](const O& o) {
          return o.max_dt_s >= o.warn_dt_s ? std::string() : "imu_max_dt_s must be >= imu_warn_dt_s";
        });
    return l;
  }();
  return list;
}

std::string PropagatorOptions::validate() const {
  std::string e = propagatorOptionList().errorText(*this);
  const std::string n = noise.validate();
  if (!n.empty()) e += (e.empty() ? "" : "\n") + n;
  return e;
}

ImuPropagator::ImuPropagator(const PropagatorOptions& options) : options_(options) { setNoise(options_.noise); }

void ImuPropagator::setNoise(const ImuNoise& n) {
  options_.noise = n;
  noise_diag_ << Vec3::Constant(n.gyro_noise_density * n.gyro_noise_density),
      Vec3::Constant(n.accel_noise_density * n.accel_noise_density), Vec3::Zero(),
      Vec3::Constant(n.gyro_random_walk * n.gyro_random_walk),
      Vec3::Constant(n.accel_random_walk * n.accel_random_walk);
}

Vec3 twoSampleAxisAngle(const Vec3& w0, const Vec3& w1, double dt) {
  return 0.5 * (w0 + w1) * dt + (dt * dt / 12.0) * w0.cross(w1);  // eq. 65
}

StepStatus ImuPropagator::propagate(const ImuSample& s0, const ImuSample& s1, ImuState* state,
                                    Mat15* Phi, Mat15* Q) const {
  if (!s0.allFinite() || !s1.allFinite()) return StepStatus::kNonFiniteSample;
  const double dt = s1.t_s - s0.t_s;
  if (!(dt > 0.0)) return StepStatus::kNonPositiveDt;
  if (dt > options_.max_dt_s) return StepStatus::kGapTooLong;
  if (!state->allFinite()) return StepStatus::kNonFiniteState;

  const Vec3& g = options_.gravity_in_w;
  const Vec3 w0 = s0.gyro_rad_s - state->bg_rad_s;
  const Vec3 w1 = s1.gyro_rad_s - state->bg_rad_s;
  const Vec3 a0 = s0.accel_m_s2 - state->ba_m_s2;
  const Vec3 a1 = s1.accel_m_s2 - state->ba_m_s2;
  const Vec3 phi = twoSampleAxisAngle(w0, w1, dt);
  const StepModel model = buildModel(phi, a0, a1);
  const Mat3 R_w_bk = state->q_w_b.toRotationMatrix();

  Vec3 dv_in_bk = Vec3::Zero();
  Vec3 dp_in_bk = Vec3::Zero();
  for (int n = 0; n < kForceTerms; ++n) {
    dv_in_bk += integral1(n) * model.u[n];
    dp_in_bk += integral2(n) * model.u[n];
  }

  const ImuState before = *state;
  state->q_w_b = (before.q_w_b * Quaternion::exp(phi)).normalized();
  state->v_b_in_w = before.v_b_in_w + g * dt + R_w_bk * dv_in_bk * dt;
  state->p_b_in_w = before.p_b_in_w + before.v_b_in_w * dt + 0.5 * g * dt * dt + R_w_bk * dp_in_bk * dt * dt;
  state->t_s = s1.t_s;

  if (Phi != nullptr) {
    Phi->setIdentity();
    if (options_.model == TransitionModel::kFirstOrder) {
      firstOrderBlocks(R_w_bk, a0, dt, Phi);
    } else {
      // eq. 39, 43, 44: exact for a world-frame rotation error, shared by both closed forms.
      Phi->block<3, 3>(kErrVel, kErrTheta) = -skew(state->v_b_in_w - before.v_b_in_w - g * dt);
      Phi->block<3, 3>(kErrPos, kErrTheta) =
          -skew(state->p_b_in_w - before.p_b_in_w - before.v_b_in_w * dt - 0.5 * g * dt * dt);
      Phi->block<3, 3>(kErrPos, kErrVel) = Mat3::Identity() * dt;
      if (options_.model == TransitionModel::kClosedForm) {
        closedFormBlocks(model, R_w_bk, dt, Phi);
      } else {
        paperEq69Blocks(phi, R_w_bk, before, *state, g, dt, Phi);
      }
    }
    if (Q != nullptr) *Q = dt > options_.warn_dt_s ? bridgedProcessNoise(*Phi, dt) : processNoise(*Phi, dt);
  }
  return dt > options_.warn_dt_s ? StepStatus::kBridgedLongStep : StepStatus::kOk;
}

Mat15 ImuPropagator::processNoise(const Mat15& Phi, double dt) const {
  // eq. 72 with G q G^T = diag(noise_diag_) (the -R blocks of G cancel in R q R^T).
  Mat15 Q;
  Q.noalias() = Phi * noise_diag_.asDiagonal() * Phi.transpose() * dt;
  return 0.5 * (Q + Q.transpose());
}

Mat15 ImuPropagator::bridgedProcessNoise(const Mat15& Phi, double dt) const {
  Vec15 diag = noise_diag_;
  diag.segment<3>(kErrTheta).array() += options_.gap_gyro_std_rad_s * options_.gap_gyro_std_rad_s * dt;
  diag.segment<3>(kErrVel).array() += options_.gap_accel_std_m_s2 * options_.gap_accel_std_m_s2 * dt;
  Mat15 Q;
  Q.noalias() = Phi * diag.asDiagonal() * Phi.transpose() * dt;
  return 0.5 * (Q + Q.transpose());
}

namespace {

// X <- Phi X for a 15-row block X, using the fixed sparsity of every IMU transition (eq. 74, and
// any product of such matrices): the dtheta rows depend only on dtheta and dbg, the bias rows are
// identity, dv does not depend on dp. 8 3x3 block products per column instead of 25.
template <typename Derived>
void applyTransitionRows(const Mat15& Phi, Eigen::MatrixBase<Derived>& X) {
  auto th = X.template middleRows<3>(kErrTheta);
  auto v = X.template middleRows<3>(kErrVel);
  auto p = X.template middleRows<3>(kErrPos);
  const auto bg = X.template middleRows<3>(kErrBg);
  const auto ba = X.template middleRows<3>(kErrBa);
  // p first: it needs the old dtheta and dv; then dv (needs old dtheta); then dtheta.
  p += Phi.block<3, 3>(kErrPos, kErrTheta) * th + Phi.block<3, 3>(kErrPos, kErrVel) * v +
       Phi.block<3, 3>(kErrPos, kErrBg) * bg + Phi.block<3, 3>(kErrPos, kErrBa) * ba;
  v += Phi.block<3, 3>(kErrVel, kErrTheta) * th + Phi.block<3, 3>(kErrVel, kErrBg) * bg +
       Phi.block<3, 3>(kErrVel, kErrBa) * ba;
  th += Phi.block<3, 3>(kErrTheta, kErrBg) * bg;
}

}  // namespace

bool hasImuTransitionStructure(const Mat15& Phi, double tol) {
  Mat15 pattern = Phi;
  // Blocks that must be exactly identity or zero.
  auto block = [&](int r, int c) { return pattern.block<3, 3>(r, c); };
  const Mat3 I = Mat3::Identity();
  double worst = 0.0;
  auto check = [&](int r, int c, bool identity) {
    worst = std::max(worst, (block(r, c) - (identity ? I : Mat3::Zero())).cwiseAbs().maxCoeff());
  };
  check(kErrTheta, kErrTheta, true);
  check(kErrTheta, kErrVel, false);
  check(kErrTheta, kErrPos, false);
  check(kErrTheta, kErrBa, false);
  check(kErrVel, kErrVel, true);
  check(kErrVel, kErrPos, false);
  check(kErrPos, kErrPos, true);
  for (int c = 0; c < kImuErrorDim; c += 3) {
    check(kErrBg, c, c == kErrBg);
    check(kErrBa, c, c == kErrBa);
  }
  return worst <= tol;
}

void propagateCovariance(const Mat15& Phi, const Mat15& Q, Eigen::MatrixXd* P) {
  assert(hasImuTransitionStructure(Phi, 1e-12));
  const Eigen::Index n_other = P->cols() - kImuErrorDim;
  // P_II <- Phi P_II Phi^T + Q, as two structured row passes.
  Mat15 A = P->topLeftCorner<kImuErrorDim, kImuErrorDim>();
  applyTransitionRows(Phi, A);
  Mat15 B = A.transpose();
  applyTransitionRows(Phi, B);
  B += Q;
  P->topLeftCorner<kImuErrorDim, kImuErrorDim>() = 0.5 * (B + B.transpose());
  if (n_other > 0) {
    auto P_IX = P->topRightCorner(kImuErrorDim, n_other);
    applyTransitionRows(Phi, P_IX);
    P->bottomLeftCorner(n_other, kImuErrorDim) = P_IX.transpose();
  }
}

}  // namespace mono_msckf
