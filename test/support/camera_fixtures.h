// Cameras the tests share, and the parameter step of their numerical derivatives.
#pragma once

#include "mono_msckf/core/camera/camera_model.h"

namespace mono_msckf {
namespace test {

// EuRoC cam0 (radtan, 752x480), as in its sensor.yaml.
CameraModel eurocCam0Model();
// A wide-angle lens on the EuRoC sensor size (equidistant, a typical Kalibr fisheye calibration).
CameraModel wideFisheyeModel();
// The camera with calibration parameter j (camera_model.h: theta) moved by delta.
CameraModel withParameterShift(const CameraModel& cam, int j, double delta);
// Central-difference step for parameter j: 1e-4 px for fx fy cx cy, 1e-7 for a distortion coefficient.
inline double parameterStep(int j) { return j < 4 ? 1e-4 : 1e-7; }

}  // namespace test
}  // namespace mono_msckf
