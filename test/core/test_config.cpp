// ParamSource / YAML reader / calibration parsing: the values that reach the filter are the values in
// the file, and every bad parameter is reported by name.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "mono_msckf/core/config/sensor_config.h"
#include "mono_msckf/core/config/yaml_param_source.h"

using namespace mono_msckf;

namespace {
YamlParamSource parse(const std::string& text) {
  YamlNode root;
  std::string err;
  EXPECT_TRUE(parseYaml(text, &root, &err)) << err;
  return YamlParamSource(root, "test.yaml");
}
const std::string kEurocCam0 = std::string(MONO_MSCKF_SHARED_DATA_DIR) + "/euroc/V1_01_easy_first5s/mav0/cam0/sensor.yaml";
const std::string kEurocImu0 = std::string(MONO_MSCKF_SHARED_DATA_DIR) + "/euroc/V1_01_easy_first5s/mav0/imu0/sensor.yaml";
}  // namespace

TEST(Yaml, NestedMapsListsAndComments) {
  auto src = parse(
      "%YAML:1.0\n"
      "# header comment\n"
      "frontend:\n"
      "  max_features: 150   # count\n"
      "  quality: 1e-3\n"
      "  name: \"a # not a comment\"\n"
      "  on: true\n"
      "  sub:\n"
      "    list: [1, 2.5, -3]\n"
      "matrix:\n"
      "- [1, 0]\n"
      "- [0, 1]\n"
      "multi: [1, 2,\n"
      "        3, 4]\n"
      "items:\n"
      "  - a\n"
      "  - b\n");
  int n = 0;
  double q = 0;
  std::string s, why;
  bool b = false;
  std::vector<double> l;
  ASSERT_TRUE(src.getInt("frontend/max_features", &n, &why));
  EXPECT_EQ(n, 150);
  ASSERT_TRUE(src.getDouble("frontend/quality", &q, &why));
  EXPECT_DOUBLE_EQ(q, 1e-3);
  ASSERT_TRUE(src.getString("frontend/name", &s, &why));
  EXPECT_EQ(s, "a # not a comment");
  ASSERT_TRUE(src.getBool("frontend/on", &b, &why));
  EXPECT_TRUE(b);
  ASSERT_TRUE(src.getDoubleList("frontend/sub/list", &l, &why));
  EXPECT_EQ(l, (std::vector<double>{1, 2.5, -3}));
  ASSERT_TRUE(src.getDoubleList("matrix", &l, &why));
  EXPECT_EQ(l, (std::vector<double>{1, 0, 0, 1}));
  ASSERT_TRUE(src.getDoubleList("multi", &l, &why));
  EXPECT_EQ(l, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_FALSE(src.has("frontend/absent"));
  EXPECT_FALSE(src.getInt("frontend/quality", &n, &why));  // 1e-3 is not an integer
  EXPECT_NE(why.find("integer"), std::string::npos);
}

TEST(Yaml, ErrorsNameTheLine) {
  YamlNode root;
  std::string err;
  EXPECT_FALSE(parseYaml("a: 1\n  b: 2\n", &root, &err));
  EXPECT_NE(err.find("line 2"), std::string::npos) << err;
  EXPECT_FALSE(parseYaml("a: [1, 2\n", &root, &err));
  EXPECT_FALSE(parseYaml("a: 1\na: 2\n", &root, &err));
  EXPECT_NE(err.find("duplicate"), std::string::npos) << err;
}

TEST(ParamReader, ReportsEveryBadKeyByName) {
  auto src = parse("a:\n  x: 1.5\n  n: abc\n");
  ParamReader r(src);
  double x = 0, missing = 7;
  int n = 3;
  EXPECT_TRUE(r.required("a/x", &x));
  EXPECT_FALSE(r.required("a/n", &n));
  EXPECT_FALSE(r.required("a/y", &missing));
  EXPECT_EQ(n, 3);         // untouched on error
  EXPECT_EQ(missing, 7);
  double opt = 2.0;
  EXPECT_FALSE(r.optional("a/z", &opt));
  EXPECT_EQ(opt, 2.0);
  ASSERT_EQ(r.errors().size(), 2u) << r.errorText();
  EXPECT_NE(r.errors()[0].find("'a/n'"), std::string::npos);
  EXPECT_NE(r.errors()[1].find("'a/y' is missing"), std::string::npos);
  std::printf("example messages:\n%s\n", r.errorText().c_str());
}

TEST(SensorConfig, EurocSensorYamlMatchesTheFile) {
  CameraCalibrationParams cam;
  std::string err;
  ASSERT_TRUE(loadEurocCameraYaml(kEurocCam0, &cam, &err)) << err;
  EXPECT_EQ(cam.distortion_model, "radtan");
  EXPECT_DOUBLE_EQ(cam.fu, 458.654);
  EXPECT_DOUBLE_EQ(cam.cv, 248.375);
  EXPECT_EQ(cam.width, 752);
  EXPECT_EQ(cam.height, 480);
  ASSERT_EQ(cam.distortion.size(), 4u);
  EXPECT_DOUBLE_EQ(cam.distortion[0], -0.28340811);
  EXPECT_NEAR(cam.T_B_C(0, 3), -0.0216401454975, 1e-12);
  EXPECT_NEAR(cam.T_B_C(1, 0), 0.999557249008, 1e-6);  // cleaned to orthonormal: within file precision
  const Eigen::Matrix3d R = cam.T_B_C.topLeftCorner<3, 3>();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  std::printf("%s\n", cam.print().c_str());

  ImuCalibrationParams imu;
  ASSERT_TRUE(loadEurocImuYaml(kEurocImu0, &imu, &err)) << err;
  EXPECT_DOUBLE_EQ(imu.noise.gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(imu.noise.accel_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(imu.rate_hz, 200.0);
}

TEST(SensorConfig, KalibrCamchainGivesTheSameExtrinsicsAsEuroc) {
  const std::string path = std::string(MONO_MSCKF_SOURCE_DIR) + "/config/kalibr_camchain_example.yaml";
  CameraCalibrationParams kal, euroc;
  std::string err;
  ASSERT_TRUE(loadKalibrCamchain(path, "cam0", &kal, &err)) << err;
  ASSERT_TRUE(loadEurocCameraYaml(kEurocCam0, &euroc, &err)) << err;
  const double diff = (kal.T_B_C - euroc.T_B_C).cwiseAbs().maxCoeff();
  std::printf("max |T_BS(kalibr) - T_BS(euroc)| = %.3g\n", diff);
  EXPECT_LT(diff, 1e-6);
  EXPECT_DOUBLE_EQ(kal.fu, euroc.fu);
  EXPECT_EQ(kal.distortion, euroc.distortion);
}

TEST(SensorConfig, RejectsAmbiguousOrBrokenExtrinsics) {
  const std::string base =
      "cam:\n  distortion_model: radtan\n  intrinsics: [400, 400, 320, 240]\n"
      "  distortion_coefficients: [0, 0, 0, 0]\n  resolution: [640, 480]\n";
  {
    auto src = parse(base);
    ParamReader r(src);
    CameraCalibrationParams c;
    readCameraCalibration(&r, "cam", &c);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.errorText().find("'cam/T_BS' is missing"), std::string::npos) << r.errorText();
  }
  {
    auto src = parse(base + "  T_BS: [2, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]\n");
    ParamReader r(src);
    CameraCalibrationParams c;
    readCameraCalibration(&r, "cam", &c);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.errorText().find("not a rotation"), std::string::npos) << r.errorText();
  }
  {
    // T_cam_imu is body->camera: a camera 10 cm ahead of the IMU along body x, rotated 90 deg about z.
    auto src = parse(base + "  T_cam_imu:\n  - [0, 1, 0, 0]\n  - [-1, 0, 0, 0.1]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n");
    ParamReader r(src);
    CameraCalibrationParams c;
    readCameraCalibration(&r, "cam", &c);
    ASSERT_TRUE(r.ok()) << r.errorText();
    // Camera origin in body = -R_c_b^T t = (0.1, 0, 0).
    EXPECT_NEAR(c.T_B_C(0, 3), 0.1, 1e-12);
    EXPECT_NEAR(c.T_B_C(1, 3), 0.0, 1e-12);
  }
}
