#include "support/camera_fixtures.h"

namespace mono_msckf {
namespace test {

CameraModel eurocCam0Model() {
  return CameraModel(DistortionModel::kRadTan, Eigen::Vector4d(458.654, 457.296, 367.215, 248.375),
                     Eigen::Vector4d(-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05), 752, 480);
}

CameraModel wideFisheyeModel() {
  return CameraModel(DistortionModel::kEquidistant, Eigen::Vector4d(350.0, 351.0, 376.0, 240.5),
                     Eigen::Vector4d(-0.0073, 0.0442, -0.0406, 0.0071), 752, 480);
}

CameraModel withParameterShift(const CameraModel& cam, int j, double delta) {
  CameraParameters t = cam.parameters();
  t[j] += delta;
  CameraModel out = cam;
  out.setParameters(t);
  return out;
}

}  // namespace test
}  // namespace mono_msckf
