#include "support/sim_runner.h"

#include <cmath>
#include <random>

#include <Eigen/Dense>

namespace mono_msckf {
namespace test {

EstimatorOptions defaultSimEstimatorOptions(const FeatureSimOptions& so) {
  EstimatorOptions eo;
  eo.propagator.noise = so.noise;
  eo.propagator.gravity_in_w = so.gravity_in_w;
  eo.extrinsics = so.extrinsics;
  eo.focal_length_px = so.focal_px;
  if (so.camera_true.width() > 0) {
    eo.camera = so.camera_nominal;
    eo.focal_length_px = 0.5 * (so.camera_nominal.fx() + so.camera_nominal.fy());
  }
  eo.pixel_noise_std_px = so.pixel_noise_px;
  eo.dynamic_init.pixel_noise_px = so.pixel_noise_px;
  eo.static_init.bg_std_rad_s = so.bg_init_std_rad_s;
  eo.static_init.ba_std_m_s2 = so.ba_init_std_m_s2;
  return eo;
}

SimRunResult runEstimatorOnSim(const SimData& d, const EstimatorOptions& eo_in, unsigned seed, bool perturb,
                               const SimInit& init, const FeatureSimOptions* so) {
  SimRunResult res;
  std::mt19937 rng(seed);
  std::normal_distribution<double> N01(0.0, 1.0);
  auto randn3 = [&]() { return Vec3(N01(rng), N01(rng), N01(rng)); };
  EstimatorOptions eo = eo_in;
  if (perturb && eo.estimate_extrinsics) {
    eo.extrinsics.q_b_c = (Quaternion::exp(eo.extrinsic_rot_std_rad * randn3()) * eo.extrinsics.q_b_c).normalized();
    eo.extrinsics.p_c_in_b += eo.extrinsic_pos_std_m * randn3();
  }
  Estimator est(eo);
  const double t_init = d.frames.front().t_s;
  ImuState x0 = truthAt(d, t_init);
  Mat15 P0 = Mat15::Zero();
  P0.diagonal() << Vec3::Constant(init.rot_std_rad * init.rot_std_rad), Vec3::Constant(init.vel_std_m_s * init.vel_std_m_s),
      Vec3::Constant(init.pos_std_m * init.pos_std_m), Vec3::Constant(eo.static_init.bg_std_rad_s * eo.static_init.bg_std_rad_s),
      Vec3::Constant(eo.static_init.ba_std_m_s2 * eo.static_init.ba_std_m_s2);
  x0.bg_rad_s.setZero();
  x0.ba_m_s2.setZero();
  if (perturb) {
    x0.q_w_b = (Quaternion::exp(init.rot_std_rad * randn3()) * x0.q_w_b).normalized();
    x0.v_b_in_w += init.vel_std_m_s * randn3();
    x0.p_b_in_w += init.pos_std_m * randn3();
  }
  std::size_t imu_i = 0;
  std::string w;
  auto feedImuUpTo = [&](double t) {
    while (imu_i < d.imu.size() && (imu_i == 0 || d.imu[imu_i - 1].t_s < t)) est.addImu(d.imu[imu_i++], &w);
  };
  feedImuUpTo(t_init);
  est.initialize(x0, P0, &w);

  double sum_sq = 0.0, nees_r = 0.0, nees_p = 0.0, feats = 0.0, ms = 0.0;
  int n = 0;
  Vec3 prev_p = d.frame_truth.front().p_b_in_w;
  for (std::size_t f = 1; f < d.frames.size(); ++f) {
    // IMU ahead of the stamp: a frame taken later than its stamp (t_d > 0) needs it.
    feedImuUpTo(d.frames[f].t_s + (eo.estimate_time_offset ? eo.max_time_offset_s : 0.0));
    EstimatorOutput out;
    const bool ok = est.addFeatures(d.frames[f], &out, &w);
    if (!ok || out.health == Health::kDiverged) {
      res.diverged = true;
      res.message = out.health_message + " / " + w;
      break;
    }
    // The estimate is at the frame's IMU time, stamp + t_d estimate.
    const ImuState gt = truthAt(d, out.state.t_s);
    res.path_length_m += (gt.p_b_in_w - prev_p).norm();
    prev_p = gt.p_b_in_w;
    const Vec3 dth = (gt.q_w_b * out.state.q_w_b.inverse()).log();
    const Vec3 dp = gt.p_b_in_w - out.state.p_b_in_w;
    const Mat3 Pr = out.P_imu.block<3, 3>(0, 0), Pp = out.P_imu.block<3, 3>(6, 6);
    const double er = dth.dot(Pr.ldlt().solve(dth)), ep = dp.dot(Pp.ldlt().solve(dp));
    res.nees_rot.push_back(er);
    res.nees_pos.push_back(ep);
    nees_r += er;
    nees_p += ep;
    sum_sq += dp.squaredNorm();
    res.max_pos_err_m = std::max(res.max_pos_err_m, dp.norm());
    res.final_pos_err_m = dp.norm();
    res.final_yaw_err_deg = std::fabs(dth.z()) * 180.0 / M_PI;
    res.final_rot_err_deg = dth.norm() * 180.0 / M_PI;
    feats += out.features_used;
    res.mean_candidates += out.candidates;
    res.mean_rejected_tri += out.rejected_triangulation;
    res.mean_rejected_parallax += out.rejected_parallax;
    res.mean_rejected_gate += out.rejected_gate;
    ms += out.timings.total_ms;
    res.final_time_offset_s = out.time_offset_s;
    res.final_time_offset_std_s = out.time_offset_std_s;
    res.time_offset_s.push_back(out.time_offset_s);
    res.pixel_noise_px.push_back(out.pixel_noise_px);
    res.time_offset_resets = out.time_offset_resets;
    res.final_camera_parameters = out.camera_parameters;
    res.final_camera_parameters_std = out.camera_parameters_std;
    res.intrinsics_resets = out.intrinsics_resets;
    res.final_extrinsics = out.extrinsics;
    res.final_P_extrinsics = out.P_extrinsics;
    res.timings.push_back(out.timings);
    ++n;
  }
  res.frames = n;
  if (n > 0) {
    res.rms_pos_err_m = std::sqrt(sum_sq / n);
    res.mean_nees_rot = nees_r / n;
    res.mean_nees_pos = nees_p / n;
    res.mean_features_used = feats / n;
    res.mean_candidates /= n;
    res.mean_rejected_tri /= n;
    res.mean_rejected_parallax /= n;
    res.mean_rejected_gate /= n;
    res.mean_total_ms = ms / n;
  }
  (void)so;
  return res;
}

}  // namespace test
}  // namespace mono_msckf
