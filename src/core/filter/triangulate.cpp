#include "mono_msckf/core/filter/triangulate.h"

#include <cmath>

#include <Eigen/Dense>

namespace mono_msckf {

const OptionList<TriangulationOptions>& triangulationOptionList() {
  using O = TriangulationOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("min_parallax_rad", &O::min_parallax_rad, checks::atLeast(0.0), "rad",
          "largest ray angle between two observations must exceed this")
        .add("min_depth_m", &O::min_depth_m, checks::positive<double>(), "m",
             "point depth in every observing camera at least")
        .add("max_depth_m", &O::max_depth_m, checks::positive<double>(), "m", "... and at most")
        .add("max_reprojection_px", &O::max_reprojection_px, checks::positive<double>(), "px",
             "rms reprojection error after refinement at most")
        .add("triangulation_max_iterations", &O::max_iterations, checks::atLeast(1), "count",
             "Gauss-Newton iterations")
        .rule("max_depth_m > min_depth_m", [](const O& o) {
          return o.max_depth_m > o.min_depth_m ? std::string() : "max_depth_m must be > min_depth_m";
        });
    return l;
  }();
  return list;
}

const char* toString(TriangulationResult r) {
  switch (r) {
    case TriangulationResult::kOk: return "ok";
    case TriangulationResult::kTooFewObservations: return "too few observations";
    case TriangulationResult::kSmallParallax: return "parallax too small";
    case TriangulationResult::kDegenerate: return "degenerate geometry";
    case TriangulationResult::kNegativeDepth: return "negative or too small depth";
    case TriangulationResult::kTooFar: return "too far";
    case TriangulationResult::kLargeReprojectionError: return "large reprojection error";
    case TriangulationResult::kNotConverged: return "refinement did not converge";
  }
  return "unknown";
}

namespace {

struct Relative {  // camera i relative to the anchor a: p_in_i = R * p_in_a + t
  Mat3 R;
  Vec3 t;
};

// Sum of squared reprojection errors at theta = (alpha, beta, rho); optionally the normal
// equations. False if the point falls behind a camera.
bool evaluate(const std::vector<Relative>& rel, const std::vector<Eigen::Vector2d>& uv, const Vec3& th,
              double* cost, Mat3* JtJ, Vec3* Jtr) {
  *cost = 0.0;
  if (JtJ) {
    JtJ->setZero();
    Jtr->setZero();
  }
  const Vec3 m(th.x(), th.y(), 1.0);
  for (std::size_t i = 0; i < rel.size(); ++i) {
    const Vec3 h = rel[i].R * m + th.z() * rel[i].t;
    if (!(h.z() > 1e-9)) return false;
    const double iz = 1.0 / h.z();
    const Eigen::Vector2d r = uv[i] - h.head<2>() * iz;
    *cost += r.squaredNorm();
    if (JtJ) {
      Eigen::Matrix<double, 2, 3> Jpi;
      Jpi << iz, 0.0, -h.x() * iz * iz, 0.0, iz, -h.y() * iz * iz;
      Mat3 dh;
      dh << rel[i].R.col(0), rel[i].R.col(1), rel[i].t;
      const Eigen::Matrix<double, 2, 3> J = Jpi * dh;  // d prediction / d theta
      *JtJ += J.transpose() * J;
      *Jtr += J.transpose() * r;
    }
  }
  return true;
}

}  // namespace

TriangulationResult triangulate(const std::vector<CameraPose>& cams,
                                const std::vector<Eigen::Vector2d>& uv,
                                const TriangulationOptions& opt, TriangulationOutput* out) {
  const std::size_t n = cams.size();
  if (n < 2 || uv.size() != n) return TriangulationResult::kTooFewObservations;

  // Parallax: largest angle between the anchor ray and any other ray, in the world frame.
  const Vec3 ray_a = (cams[0].R_w_c * Vec3(uv[0].x(), uv[0].y(), 1.0)).normalized();
  double max_angle = 0.0;
  for (std::size_t i = 1; i < n; ++i) {
    const Vec3 ray = (cams[i].R_w_c * Vec3(uv[i].x(), uv[i].y(), 1.0)).normalized();
    max_angle = std::max(max_angle, std::atan2(ray_a.cross(ray).norm(), ray_a.dot(ray)));
  }
  out->parallax_rad = max_angle;
  if (max_angle < opt.min_parallax_rad) return TriangulationResult::kSmallParallax;

  // Linear guess: each observation gives two planes (r1 - u r3).(X - c) = 0, (r2 - v r3).(X - c) = 0.
  Mat3 AtA = Mat3::Zero();
  Vec3 Atb = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Mat3 R_c_w = cams[i].R_w_c.transpose();
    for (int k = 0; k < 2; ++k) {
      const Vec3 a = (R_c_w.row(k) - uv[i](k) * R_c_w.row(2)).transpose();
      AtA += a * a.transpose();
      Atb += a * a.dot(cams[i].p_c_in_w);
    }
  }
  Eigen::SelfAdjointEigenSolver<Mat3> eig(AtA);
  const Vec3 ev = eig.eigenvalues();
  if (!(ev(0) > 1e-12 * ev(2))) return TriangulationResult::kDegenerate;
  const Vec3 X0 = eig.eigenvectors() * ((eig.eigenvectors().transpose() * Atb).cwiseQuotient(ev));

  const Mat3 R_a_w = cams[0].R_w_c.transpose();
  const Vec3 p_a0 = R_a_w * (X0 - cams[0].p_c_in_w);
  Vec3 th;
  if (p_a0.z() > opt.min_depth_m * 0.1) {
    th = Vec3(p_a0.x() / p_a0.z(), p_a0.y() / p_a0.z(), 1.0 / p_a0.z());
  } else {
    // The linear guess fell behind the anchor (noise on a low-parallax ray): start along the
    // anchor ray at a moderate depth and let the refinement decide.
    th = Vec3(uv[0].x(), uv[0].y(), 1.0 / 5.0);
  }

  std::vector<Relative> rel(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Mat3 R_i_w = cams[i].R_w_c.transpose();
    rel[i].R = R_i_w * cams[0].R_w_c;
    rel[i].t = R_i_w * (cams[0].p_c_in_w - cams[i].p_c_in_w);
  }

  // Levenberg-Marquardt.
  double cost;
  Mat3 JtJ;
  Vec3 Jtr;
  if (!evaluate(rel, uv, th, &cost, &JtJ, &Jtr)) return TriangulationResult::kNegativeDepth;
  double lambda = 1e-3;
  int it = 0;
  for (; it < opt.max_iterations; ++it) {
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Mat3 A = JtJ;
      A.diagonal() *= (1.0 + lambda);
      const Vec3 step = A.ldlt().solve(Jtr);
      if (!step.allFinite()) return TriangulationResult::kNotConverged;
      const Vec3 th_new = th + step;
      double cost_new;
      if (evaluate(rel, uv, th_new, &cost_new, nullptr, nullptr) && cost_new < cost) {
        const double rel_change = step.norm() / std::max(th.norm(), 1e-12);
        th = th_new;
        cost = cost_new;
        lambda = std::max(lambda * 0.1, 1e-10);
        improved = true;
        evaluate(rel, uv, th, &cost, &JtJ, &Jtr);
        if (rel_change < 1e-10) it = opt.max_iterations;  // converged
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;  // at a minimum (no step decreases the cost)
  }
  out->iterations = it;
  if (!std::isfinite(cost)) return TriangulationResult::kNotConverged;

  if (!(th.z() > 0.0)) return TriangulationResult::kNegativeDepth;
  const Vec3 p_a(th.x() / th.z(), th.y() / th.z(), 1.0 / th.z());
  out->p_in_w = cams[0].R_w_c * p_a + cams[0].p_c_in_w;
  out->rms_reprojection = std::sqrt(cost / static_cast<double>(n));
  if (p_a.z() > opt.max_depth_m) return TriangulationResult::kTooFar;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = (rel[i].R * p_a + rel[i].t).z();
    if (!(z > opt.min_depth_m)) return TriangulationResult::kNegativeDepth;
  }
  if (out->rms_reprojection > opt.maxReprojectionNormalized()) return TriangulationResult::kLargeReprojectionError;
  return TriangulationResult::kOk;
}

}  // namespace mono_msckf
