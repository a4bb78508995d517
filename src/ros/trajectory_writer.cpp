#include "mono_msckf/ros/trajectory_writer.h"

#include <cmath>
#include <iomanip>

namespace mono_msckf {

bool TrajectoryWriter::open(const std::string& out_dir, std::string* error) {
  tum_.open(out_dir + "/trajectory.tum");
  csv_.open(out_dir + "/trajectory.csv");
  cov_.open(out_dir + "/covariance.csv");
  if (!tum_ || !csv_ || !cov_) {
    *error = "cannot create trajectory files in " + out_dir;
    return false;
  }
  tum_ << "# t[s] x y z qx qy qz qw  (IMU/body pose in the world frame, Hamilton, body->world)\n";
  csv_ << "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z [],"
          "v_RS_R_x [m s^-1],v_RS_R_y [m s^-1],v_RS_R_z [m s^-1],b_w_RS_S_x [rad s^-1],b_w_RS_S_y [rad s^-1],"
          "b_w_RS_S_z [rad s^-1],b_a_RS_S_x [m s^-2],b_a_RS_S_y [m s^-2],b_a_RS_S_z [m s^-2]\n";
  cov_ << "t";
  for (const char* block : {"P_theta", "P_pos"})
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cov_ << ',' << block << r << c;
  cov_ << '\n' << std::setprecision(9) << std::scientific;
  tum_ << std::setprecision(9) << std::fixed;
  csv_ << std::setprecision(9) << std::fixed;
  return true;
}

void TrajectoryWriter::write(const ImuState& s, const Mat15& P_imu) {
  const Quaternion q = s.q_w_b.normalized().canonical();
  const Vec3& p = s.p_b_in_w;
  tum_ << s.t_s << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z()
       << ' ' << q.w() << '\n';
  const long long t_ns = std::llround(s.t_s * 1e9);
  csv_ << t_ns << ',' << p.x() << ',' << p.y() << ',' << p.z() << ',' << q.w() << ',' << q.x() << ',' << q.y() << ','
       << q.z() << ',' << s.v_b_in_w.x() << ',' << s.v_b_in_w.y() << ',' << s.v_b_in_w.z() << ',' << s.bg_rad_s.x()
       << ',' << s.bg_rad_s.y() << ',' << s.bg_rad_s.z() << ',' << s.ba_m_s2.x() << ',' << s.ba_m_s2.y() << ','
       << s.ba_m_s2.z() << '\n';
  cov_ << std::setprecision(9) << std::fixed << s.t_s << std::scientific;
  for (int block : {kErrTheta, kErrPos})
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cov_ << ',' << P_imu(block + r, block + c);
  cov_ << '\n';
  ++lines_;
}

bool TimingWriter::open(const std::string& path, std::string* error) {
  f_.open(path);
  if (!f_) {
    *error = "cannot create " + path;
    return false;
  }
  f_ << "t,frontend_ms,backend_ms,fe_detect_ms,fe_track_ms,fe_ransac_ms,fe_orb_gate_ms,be_propagate_ms,"
        "be_augment_ms,be_triangulate_ms,be_update_ms,be_prune_ms,features,features_used,initialized,max_displacement_px,zupt,"
        "be_dynamic_init_ms,slam_features,slam_updates\n";
  f_ << std::setprecision(4) << std::fixed;
  return true;
}

void TimingWriter::write(const FrameTiming& t) {
  f_ << std::setprecision(9) << t.t_s << std::setprecision(4) << ',' << t.frontend_ms << ',' << t.backend_ms << ','
     << t.fe.detect_ms << ',' << t.fe.track_ms << ',' << t.fe.ransac_ms << ',' << t.fe.orb_gate_ms << ','
     << t.be.propagate_ms << ',' << t.be.augment_ms << ',' << t.be.triangulate_ms << ',' << t.be.update_ms << ','
     << t.be.prune_ms << ',' << t.features << ',' << t.features_used << ',' << (t.initialized ? 1 : 0) << ',' << t.max_displacement_px << ','
     << (t.zupt ? 1 : 0) << ',' << t.be.dynamic_init_ms << ',' << t.slam_features << ',' << t.slam_updates << '\n';
}

bool InitializationWriter::open(const std::string& out_dir, std::string* error) {
  init_.open(out_dir + "/initialization.csv");
  window_.open(out_dir + "/initialization_window.csv");
  if (!init_ || !window_) {
    *error = "cannot create initialization files in " + out_dir;
    return false;
  }
  init_ << "t,method,px,py,pz,qx,qy,qz,qw,vx,vy,vz,bgx,bgy,bgz,bax,bay,baz";
  for (int r = 0; r < 15; ++r)
    for (int c = 0; c < 15; ++c) init_ << ",P" << r << '_' << c;
  init_ << '\n';
  window_ << "init,t,px,py,pz,qx,qy,qz,qw,vx,vy,vz\n";
  return true;
}

void InitializationWriter::write(const EstimatorOutput& out) {
  const ImuState& s = out.state;
  const Quaternion q = s.q_w_b.normalized().canonical();
  init_ << std::setprecision(9) << std::fixed << s.t_s << ',' << (out.init_method == InitMethod::kMotion ? "motion" : "still")
        << ',' << s.p_b_in_w.x() << ',' << s.p_b_in_w.y() << ',' << s.p_b_in_w.z() << ',' << q.x() << ',' << q.y()
        << ',' << q.z() << ',' << q.w() << ',' << s.v_b_in_w.x() << ',' << s.v_b_in_w.y() << ',' << s.v_b_in_w.z()
        << ',' << s.bg_rad_s.x() << ',' << s.bg_rad_s.y() << ',' << s.bg_rad_s.z() << ',' << s.ba_m_s2.x() << ','
        << s.ba_m_s2.y() << ',' << s.ba_m_s2.z() << std::scientific;
  for (int r = 0; r < 15; ++r)
    for (int c = 0; c < 15; ++c) init_ << ',' << out.P_imu(r, c);
  init_ << '\n';
  for (const ImuState& w : out.init_window) {
    const Quaternion qw = w.q_w_b.normalized().canonical();
    window_ << std::setprecision(9) << std::fixed << count_ << ',' << w.t_s << ',' << w.p_b_in_w.x() << ','
            << w.p_b_in_w.y() << ',' << w.p_b_in_w.z() << ',' << qw.x() << ',' << qw.y() << ',' << qw.z() << ','
            << qw.w() << ',' << w.v_b_in_w.x() << ',' << w.v_b_in_w.y() << ',' << w.v_b_in_w.z() << '\n';
  }
  init_.flush();
  window_.flush();
  ++count_;
}

}  // namespace mono_msckf
