#include "support/feature_sim.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace mono_msckf {
namespace test {

Extrinsics FeatureSimOptions::defaultExtrinsics() {
  Mat3 R_b_c;
  // Camera axes in the body frame: x_c = -y_b, y_c = -z_b, z_c = +x_b (optical axis forward).
  R_b_c.col(0) = Vec3(0.0, -1.0, 0.0);
  R_b_c.col(1) = Vec3(0.0, 0.0, -1.0);
  R_b_c.col(2) = Vec3(1.0, 0.0, 0.0);
  Extrinsics e;
  e.q_b_c = Quaternion::fromRotationMatrix(expSO3(Vec3(0.01, -0.02, 0.015)) * R_b_c);
  e.p_c_in_b = Vec3(0.05, -0.03, 0.01);
  return e;
}

namespace {

struct Track {
  std::uint64_t id;
  int landmark;
  int age;
  int max_age;
  Eigen::Vector2f px;
  Eigen::Vector2d drift = Eigen::Vector2d::Zero();  // track_drift_px's random walk, normalized units
};

// Projects landmark l seen from the camera of body pose (R, p); false if not in the image.
bool projectLandmark(const Vec3& l, const Mat3& R_w_b, const Vec3& p_b, const Extrinsics& e,
                     const FeatureSimOptions& o, Eigen::Vector2d* uv) {
  const Vec3 p_in_c = e.q_b_c.conjugate().rotate(R_w_b.transpose() * (l - p_b) - e.p_c_in_b);
  if (p_in_c.z() < 0.3) return false;
  *uv = p_in_c.head<2>() / p_in_c.z();
  const double margin = 5.0;
  if (o.camera_true.width() > 0) {
    if (uv->norm() > 1.5) return false;  // beyond the lens' calibrated field (radtan folds back)
    return o.camera_true.inImage(o.camera_true.distort(*uv), margin);
  }
  const double u = o.focal_px * uv->x() + 0.5 * o.width_px, v = o.focal_px * uv->y() + 0.5 * o.height_px;
  return u > margin && u < o.width_px - margin && v > margin && v < o.height_px - margin;
}

}  // namespace

SimData simulate(const FeatureSimOptions& o) {
  SimData d;
  d.extrinsics = o.extrinsics;
  d.trajectory = o.trajectory;
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> N01(0.0, 1.0);
  std::uniform_real_distribution<double> U01(0.0, 1.0);

  // Landmarks.
  while (static_cast<int>(d.landmarks.size()) < o.num_landmarks) {
    Vec3 l;
    for (int i = 0; i < 3; ++i) l(i) = o.room_min(i) + (o.room_max(i) - o.room_min(i)) * U01(rng);
    if ((l.head<2>() - o.trajectory.center.head<2>()).norm() < o.min_horizontal_dist_m) continue;
    d.landmarks.push_back(l);
  }

  // IMU with bias random walk.
  const SinusoidTrajectory traj(o.trajectory);
  const double dt = 1.0 / o.imu_rate_hz;
  const int n_imu = static_cast<int>(std::ceil(o.duration_s * o.imu_rate_hz)) + 2;
  Vec3 bg, ba;
  for (int i = 0; i < 3; ++i) {
    bg(i) = o.bg_init_std_rad_s * N01(rng);
    ba(i) = o.ba_init_std_m_s2 * N01(rng);
  }
  const double sg = o.noise.gyro_noise_density / std::sqrt(dt), sa = o.noise.accel_noise_density / std::sqrt(dt);
  const double swg = o.noise.gyro_random_walk * std::sqrt(dt), swa = o.noise.accel_random_walk * std::sqrt(dt);
  for (int k = 0; k < n_imu; ++k) {
    const double t = o.t0_s + k * dt;
    const TrajectorySample ts = traj.at(t);
    ImuSample s;
    s.t_s = t;
    const Mat3 R = ts.q_w_b.toRotationMatrix();
    s.gyro_rad_s = ts.w_in_b + bg;
    s.accel_m_s2 = R.transpose() * (ts.a_in_w - o.gravity_in_w) + ba;
    if (o.imu_noise) {
      for (int i = 0; i < 3; ++i) {
        s.gyro_rad_s(i) += sg * N01(rng);
        s.accel_m_s2(i) += sa * N01(rng);
      }
    }
    ImuState x;
    x.t_s = t;
    x.q_w_b = ts.q_w_b;
    x.p_b_in_w = ts.p_b_in_w;
    x.v_b_in_w = ts.v_b_in_w;
    x.bg_rad_s = bg;
    x.ba_m_s2 = ba;
    d.imu.push_back(s);
    d.imu_truth.push_back(x);
    if (o.imu_noise) {
      for (int i = 0; i < 3; ++i) {
        bg(i) += swg * N01(rng);
        ba(i) += swa * N01(rng);
      }
    }
  }

  // Frames with tracks of limited length.
  std::vector<Track> tracks;
  std::vector<char> in_use(d.landmarks.size(), 0);
  std::uint64_t next_id = 1;
  const double sigma_uv = o.pixel_noise_px / o.focal_px;
  const int n_frames = static_cast<int>(std::floor((o.duration_s - 0.01) * o.cam_rate_hz));
  std::vector<int> order(d.landmarks.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  for (int f = 0; f < n_frames; ++f) {
    const double t = o.t0_s + o.cam_time_offset_s + f / o.cam_rate_hz;
    const TrajectorySample ts = traj.at(t);
    const Mat3 R = ts.q_w_b.toRotationMatrix();
    FeatureFrame frame;
    frame.t_s = t + o.image_stamp_delay_s;
    double max_disp = -1.0;
    int tracked = 0;
    std::vector<Track> kept;
    auto emit = [&](Track& tr, const Eigen::Vector2d& uv_true, bool is_new) {
      FeatureObservation ob;
      ob.id = tr.id;
      Eigen::Vector2f px;
      if (o.camera_true.width() > 0) {
        Eigen::Vector2d p = o.camera_true.distort(uv_true) +
                            o.pixel_noise_px * Eigen::Vector2d(N01(rng), N01(rng));
        if (!is_new && o.outlier_prob > 0.0 && U01(rng) < o.outlier_prob) {
          const double a = 2.0 * M_PI * U01(rng);
          p += o.outlier_px * Eigen::Vector2d(std::cos(a), std::sin(a));
        }
        px = p.cast<float>();
        if (!o.camera_nominal.undistort(px.cast<double>(), &ob.uv_norm)) return;
      } else {
        ob.uv_norm = uv_true + Eigen::Vector2d(sigma_uv * N01(rng), sigma_uv * N01(rng));
        if (!is_new && o.outlier_prob > 0.0 && U01(rng) < o.outlier_prob) {
          const double a = 2.0 * M_PI * U01(rng);
          ob.uv_norm += (o.outlier_px / o.focal_px) * Eigen::Vector2d(std::cos(a), std::sin(a));
        }
        px = Eigen::Vector2f(static_cast<float>(o.focal_px * ob.uv_norm.x() + 0.5 * o.width_px),
                             static_cast<float>(o.focal_px * ob.uv_norm.y() + 0.5 * o.height_px));
      }
      if (!is_new) max_disp = std::max(max_disp, static_cast<double>((px - tr.px).norm()));
      tr.px = px;
      ob.px = px;
      ob.track_length = tr.age;
      ob.gate = is_new ? GateResult::kNew : GateResult::kInlier;
      frame.features.push_back(ob);
    };
    for (Track& tr : tracks) {
      Eigen::Vector2d uv;
      if (tr.age >= tr.max_age || U01(rng) < o.track_loss_prob ||
          !projectLandmark(d.landmarks[tr.landmark], R, ts.p_b_in_w, o.extrinsics, o, &uv)) {
        in_use[tr.landmark] = 0;
        continue;
      }
      ++tr.age;
      if (o.track_drift_px > 0.0) tr.drift += (o.track_drift_px / o.focal_px) * Eigen::Vector2d(N01(rng), N01(rng));
      emit(tr, uv + tr.drift, false);
      ++tracked;
      kept.push_back(tr);
    }
    tracks.swap(kept);
    // New tracks on visible, unused landmarks, in random order.
    std::shuffle(order.begin(), order.end(), rng);
    for (int li : order) {
      if (static_cast<int>(tracks.size()) >= o.features_per_frame) break;
      if (in_use[li]) continue;
      Eigen::Vector2d uv;
      if (!projectLandmark(d.landmarks[li], R, ts.p_b_in_w, o.extrinsics, o, &uv)) continue;
      Track tr{next_id++, li, 1, 2 + static_cast<int>(U01(rng) * (o.max_track_frames - 1)), Eigen::Vector2f::Zero()};
      in_use[li] = 1;
      d.track_landmark[tr.id] = li;
      emit(tr, uv, true);
      tracks.push_back(tr);
    }
    frame.num_tracked = tracked;
    frame.max_displacement_px = max_disp;
    d.frames.push_back(frame);
    d.frame_truth.push_back(truthAt(d, t));
  }
  return d;
}

ImuState truthAt(const SimData& d, double t) {
  // The trajectory is analytic: recompute the pose at t exactly; biases from the sample before t.
  auto it = std::upper_bound(d.imu_truth.begin(), d.imu_truth.end(), t,
                             [](double tt, const ImuState& s) { return tt < s.t_s; });
  const ImuState& before = (it == d.imu_truth.begin()) ? *it : *(it - 1);
  ImuState x = before;
  const TrajectorySample ts = SinusoidTrajectory(d.trajectory).at(t);
  x.t_s = t;
  x.q_w_b = ts.q_w_b;
  x.p_b_in_w = ts.p_b_in_w;
  x.v_b_in_w = ts.v_b_in_w;
  return x;
}

}  // namespace test
}  // namespace mono_msckf
