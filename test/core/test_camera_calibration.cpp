// Calibration loaders: EuRoC sensor.yaml (T_BS camera -> body), Kalibr camchain (T_cam_imu IMU ->
// camera), IMU noise yaml, and the YAML-subset reader behind them.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "support/frontend_test_data.h"
#include "mono_msckf/core/camera/calibration.h"
#include "mono_msckf/core/camera/calibration_writer.h"
#include "mono_msckf/core/config/param_source.h"
#include "mono_msckf/core/config/yaml_param_source.h"
#include "mono_msckf/core/camera/yaml_document.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = std::string(::testing::TempDir()) + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// EuRoC cam0 T_BS, row-major (the values of the real sensor.yaml).
const double kTbs[16] = {0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
                         0.999557249008,  0.0149672133247, 0.025715529948,   -0.064676986768,
                         -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
                         0.0, 0.0, 0.0, 1.0};

std::string kalibrCamchainFromTbs() {
  // T_cam_imu = T_BS^-1 = [R^T, -R^T t].
  Mat3 R;
  Vec3 t;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = kTbs[4 * i + j];
    t[i] = kTbs[4 * i + 3];
  }
  const Mat3 Rt = R.transpose();
  const Vec3 ti = -Rt * t;
  char buf[4096];
  std::snprintf(buf, sizeof(buf),
                "cam0:\n  T_cam_imu:\n  - [%.15g, %.15g, %.15g, %.15g]\n  - [%.15g, %.15g, %.15g, %.15g]\n"
                "  - [%.15g, %.15g, %.15g, %.15g]\n  - [0.0, 0.0, 0.0, 1.0]\n  cam_overlaps: []\n"
                "  camera_model: pinhole\n  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n"
                "  distortion_model: radtan\n  intrinsics: [458.654, 457.296, 367.215, 248.375]\n"
                "  resolution: [752, 480]\n  rostopic: /cam0/image_raw\n  timeshift_cam_imu: 0.0\n",
                Rt(0, 0), Rt(0, 1), Rt(0, 2), ti[0], Rt(1, 0), Rt(1, 1), Rt(1, 2), ti[1], Rt(2, 0), Rt(2, 1), Rt(2, 2),
                ti[2]);
  return buf;
}

}  // namespace

TEST(Calibration, LoadsRealEurocSensorYaml) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  CameraCalibration c;
  std::string err;
  ASSERT_TRUE(loadEurocCameraYaml(test::eurocMavDir() + "/cam0/sensor.yaml", &c, &err)) << err;
  c.print(std::cout);
  EXPECT_EQ(c.distortion_model, DistortionModel::kRadTan);
  EXPECT_EQ(c.width_px, 752);
  EXPECT_EQ(c.height_px, 480);
  EXPECT_DOUBLE_EQ(c.rate_hz, 20.0);
  EXPECT_DOUBLE_EQ(c.intrinsics[0], 458.654);
  EXPECT_DOUBLE_EQ(c.intrinsics[3], 248.375);
  EXPECT_DOUBLE_EQ(c.distortion[0], -0.28340811);
  EXPECT_DOUBLE_EQ(c.distortion[3], 1.76187114e-05);
  // T_BS maps camera to body: its columns are the camera axes in the body frame.
  const Mat3 R = c.extrinsics.q_b_c.toRotationMatrix();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(R(i, j), kTbs[4 * i + j], 1e-4);
  EXPECT_NEAR(c.extrinsics.p_c_in_b.x(), -0.0216401454975, 1e-12);
  EXPECT_NEAR(c.extrinsics.p_c_in_b.y(), -0.064676986768, 1e-12);
  EXPECT_NEAR(c.extrinsics.p_c_in_b.z(), 0.00981073058949, 1e-12);
}

TEST(Calibration, KalibrCamchainGivesTheSameExtrinsicsAsEuroc) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  CameraCalibration euroc, kalibr;
  std::string err;
  ASSERT_TRUE(loadEurocCameraYaml(test::eurocMavDir() + "/cam0/sensor.yaml", &euroc, &err)) << err;
  const std::string path = writeTemp("camchain.yaml", kalibrCamchainFromTbs());
  ASSERT_TRUE(loadKalibrCamchain(path, "cam0", &kalibr, &err)) << err;
  const double rot_err = angleBetween(euroc.extrinsics.q_b_c, kalibr.extrinsics.q_b_c);
  const double pos_err = (euroc.extrinsics.p_c_in_b - kalibr.extrinsics.p_c_in_b).norm();
  std::printf("[measured] EuRoC T_BS vs Kalibr T_cam_imu (inverse): %.3g rad, %.3g m\n", rot_err, pos_err);
  EXPECT_LT(rot_err, 1e-9);
  EXPECT_LT(pos_err, 1e-9);
  EXPECT_EQ(kalibr.intrinsics, euroc.intrinsics);
  EXPECT_EQ(kalibr.distortion, euroc.distortion);
  EXPECT_FALSE(loadKalibrCamchain(path, "cam1", &kalibr, &err));
  EXPECT_NE(err.find("cam1"), std::string::npos);
}

TEST(Calibration, SensorYamlWithoutHeaderAndEquidistant) {
  const std::string text =
      "sensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.1,\n"
      "         0.0, 1.0, 0.0, 0.2,\n         0.0, 0.0, 1.0, 0.3,\n         0.0, 0.0, 0.0, 1.0]\n"
      "rate_hz: 30\nresolution: [640, 480]\ncamera_model: pinhole\n"
      "intrinsics: [280.0, 281.0, 320.0, 240.0] #fu, fv, cu, cv\n"
      "distortion_model: equidistant\ndistortion_coefficients: [0.01, -0.02, 0.003, -0.0004]\n";
  CameraCalibration c;
  std::string err;
  ASSERT_TRUE(loadEurocCameraYaml(writeTemp("fisheye.yaml", text), &c, &err)) << err;
  EXPECT_EQ(c.distortion_model, DistortionModel::kEquidistant);
  EXPECT_DOUBLE_EQ(c.rate_hz, 30.0);
  EXPECT_DOUBLE_EQ(c.distortion[3], -0.0004);
  EXPECT_NEAR((c.extrinsics.p_c_in_b - Vec3(0.1, 0.2, 0.3)).norm(), 0.0, 1e-15);
}

TEST(Calibration, ErrorsNameTheProblem) {
  CameraCalibration c;
  std::string err;
  EXPECT_FALSE(loadEurocCameraYaml("/nonexistent/sensor.yaml", &c, &err));
  EXPECT_NE(err.find("cannot open"), std::string::npos);

  const std::string base =
      "resolution: [752, 480]\ncamera_model: pinhole\nintrinsics: [458.6, 457.3, 367.2, 248.4]\n"
      "distortion_model: radial-tangential\ndistortion_coefficients: [-0.28, 0.07, 0.0002, 0.00002]\n";
  EXPECT_FALSE(loadEurocCameraYaml(writeTemp("no_tbs.yaml", base), &c, &err));
  EXPECT_NE(err.find("T_BS"), std::string::npos) << err;

  const std::string skewed = base + "T_BS:\n  cols: 4\n  rows: 4\n  data: [1, 0.2, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n";
  EXPECT_FALSE(loadEurocCameraYaml(writeTemp("skewed.yaml", skewed), &c, &err));
  EXPECT_NE(err.find("orthonormal"), std::string::npos) << err;

  const std::string short_data = base + "T_BS:\n  cols: 4\n  rows: 4\n  data: [1, 0, 0, 0, 0, 1, 0, 0]\n";
  EXPECT_FALSE(loadEurocCameraYaml(writeTemp("short.yaml", short_data), &c, &err));
  EXPECT_NE(err.find("'T_BS' must have 16 numbers, has 8"), std::string::npos) << err;
  EXPECT_NE(err.find("short.yaml"), std::string::npos) << err;

  std::string omni = base + "T_BS:\n  cols: 4\n  rows: 4\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n";
  omni.replace(omni.find("pinhole"), 7, "omni");
  EXPECT_FALSE(loadEurocCameraYaml(writeTemp("omni.yaml", omni), &c, &err));
  EXPECT_NE(err.find("camera_model"), std::string::npos) << err;

  std::string bad_model = base + "T_BS:\n  cols: 4\n  rows: 4\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n";
  bad_model.replace(bad_model.find("radial-tangential"), 17, "kannala");
  EXPECT_FALSE(loadEurocCameraYaml(writeTemp("kannala.yaml", bad_model), &c, &err));
  EXPECT_NE(err.find("distortion_model"), std::string::npos) << err;
}

TEST(Calibration, LoadsImuNoiseFromEurocAndKalibr) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  ImuNoise n;
  double rate = 0.0;
  std::string err;
  ASSERT_TRUE(loadImuNoiseYaml(test::eurocMavDir() + "/imu0/sensor.yaml", &n, &rate, &err)) << err;
  EXPECT_DOUBLE_EQ(n.gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(n.gyro_random_walk, 1.9393e-05);
  EXPECT_DOUBLE_EQ(n.accel_noise_density, 2.0e-3);
  EXPECT_DOUBLE_EQ(n.accel_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(rate, 200.0);
  const std::string kalibr =
      "accelerometer_noise_density: 0.01\naccelerometer_random_walk: 0.0002\ngyroscope_noise_density: 0.005\n"
      "gyroscope_random_walk: 4.0e-06\nrostopic: /imu0\nupdate_rate: 400.0\n";
  ASSERT_TRUE(loadImuNoiseYaml(writeTemp("imu.yaml", kalibr), &n, &rate, &err)) << err;
  EXPECT_DOUBLE_EQ(n.gyro_noise_density, 0.005);
  EXPECT_DOUBLE_EQ(rate, 400.0);
  EXPECT_FALSE(loadImuNoiseYaml(writeTemp("imu_bad.yaml", "gyroscope_noise_density: 0.005\n"), &n, &rate, &err));
  EXPECT_NE(err.find("gyroscope_random_walk"), std::string::npos) << err;
}

TEST(YamlDocument, ParsesNestedStructuresAndRejectsWhatTheReadersCannotTrust) {
  YamlNode root;
  std::string err;
  ASSERT_TRUE(parseYaml("%YAML:1.0\n---\na: 1 # c\nb:\n  c: [1, [2, 3], 'x y']\n  d:\n  - 4\n  - [5, 6]\n"
                              "e: \"quoted # not a comment\"\nf: []\ng: {}\n",
                              &root, &err))
      << err;
  double a = 0;
  ASSERT_TRUE(root.find("a") && root.find("a")->asDouble(&a));
  EXPECT_EQ(a, 1.0);
  const YamlNode* b = root.find("b");
  ASSERT_TRUE(b && b->isMap());
  const YamlNode* c = b->find("c");
  ASSERT_TRUE(c && c->isSequence() && c->items().size() == 3);
  EXPECT_TRUE(c->items()[1].isSequence());
  EXPECT_EQ(c->items()[2].scalar(), "x y");
  std::vector<double> d;
  ASSERT_TRUE(b->find("d")->asFlatDoubles(&d));
  EXPECT_EQ(d, (std::vector<double>{4, 5, 6}));
  EXPECT_EQ(root.find("e")->scalar(), "quoted # not a comment");
  EXPECT_TRUE(root.find("f")->isSequence());
  EXPECT_TRUE(root.find("g")->isMap());
  // Anchors are YAML (yaml-cpp resolves them).
  ASSERT_TRUE(parseYaml("a: &k [1, 2]\nb: *k\n", &root, &err)) << err;
  std::vector<double> anchored;
  ASSERT_TRUE(root.find("b")->asDoubles(&anchored));
  EXPECT_EQ(anchored, (std::vector<double>{1, 2}));
  // Errors name the (1-based) line.
  EXPECT_FALSE(parseYaml("a: 1\nb: [1, 2\n", &root, &err));
  EXPECT_NE(err.find("line "), std::string::npos) << err;
  EXPECT_FALSE(parseYaml("a: 1\nb:\n  c: 1\n  c: 2\n", &root, &err));
  EXPECT_NE(err.find("duplicate key 'c'"), std::string::npos) << err;
  EXPECT_NE(err.find("line 4"), std::string::npos) << err;
  EXPECT_FALSE(parseYaml("a: 1\n   b: 2\n", &root, &err));
  EXPECT_FALSE(parseYaml("just text\n", &root, &err));
  EXPECT_NE(err.find("not a mapping"), std::string::npos) << err;
  EXPECT_FALSE(parseYaml("- 1\n- 2\n", &root, &err));
}

// The estimated calibration written back (calibration_writer.h) reads back through the same loaders
// a user's files go through, with the same values; the 1-sigma are in the comments.
TEST(CalibrationWriter, CamchainAndSensorYamlReadBackToTheWrittenValues) {
  EstimatedCalibration c;
  c.camera.extrinsics.q_b_c = (Quaternion::exp(Vec3(0.01, -0.02, 1.5))).normalized();
  c.camera.extrinsics.p_c_in_b = Vec3(-0.0216, -0.0647, 0.0098);
  c.camera.distortion = Eigen::Vector4d(-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05);
  c.extrinsics_estimated = true;
  c.extrinsics_cov.diagonal() << 1e-6, 1e-6, 4e-6, 1e-6, 4e-6, 9e-6;
  c.timeshift_cam_imu_s = -0.004987;
  c.timeshift_estimated = true;
  c.timeshift_std_s = 3.1e-5;
  c.provenance = "unit test";
  const std::string dir = ::testing::TempDir();
  const std::string chain = dir + "/mm_camchain.yaml", asl = dir + "/mm_sensor.yaml";
  std::string error;
  ASSERT_TRUE(writeKalibrCamchain(chain, c, &error)) << error;
  ASSERT_TRUE(writeAslCameraYaml(asl, c, &error)) << error;

  CameraCalibration from_chain, from_asl;
  ASSERT_TRUE(loadKalibrCamchain(chain, "cam0", &from_chain, &error)) << error;
  ASSERT_TRUE(loadEurocCameraYaml(asl, &from_asl, &error)) << error;
  for (const CameraCalibration* r : {&from_chain, &from_asl}) {
    EXPECT_LT(angleBetween(r->extrinsics.q_b_c, c.camera.extrinsics.q_b_c), 1e-9);
    EXPECT_LT((r->extrinsics.p_c_in_b - c.camera.extrinsics.p_c_in_b).norm(), 1e-10);
    EXPECT_LT((r->intrinsics - c.camera.intrinsics).norm(), 1e-9);
    EXPECT_LT((r->distortion - c.camera.distortion).norm(), 1e-12);
    EXPECT_EQ(r->distortion_model, c.camera.distortion_model);
    EXPECT_EQ(r->width_px, c.camera.width_px);
  }
  EXPECT_EQ(from_asl.rate_hz, c.camera.rate_hz);
  YamlParamSource src;
  ASSERT_TRUE(YamlParamSource::fromFile(chain, &src, &error)) << error;
  ParamReader reader(src);
  double shift = 0.0;
  ASSERT_TRUE(reader.required("cam0/timeshift_cam_imu", &shift));
  EXPECT_NEAR(shift, c.timeshift_cam_imu_s, 1e-12);
  // The sigma comments: rotation 0.0573 deg (1e-3 rad), position 3 mm (the last axis), time 0.031 ms.
  std::ifstream f(chain);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("0.0573"), std::string::npos) << text;
  EXPECT_NE(text.find(" 3 mm"), std::string::npos) << text;
  EXPECT_NE(text.find("0.031 ms"), std::string::npos) << text;
}
