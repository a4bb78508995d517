#include "frontend_test_data.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "support/shared_data.h"

namespace mono_msckf {
namespace test {

std::string eurocMavDir() { return sharedDataDir() + "/euroc/V1_01_easy_first5s/mav0"; }

EurocFrames loadEurocFrames(int max_frames) {
  EurocFrames f;
  const std::string dir = eurocMavDir() + "/cam0";
  std::ifstream csv(dir + "/data.csv");
  std::string line;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos) continue;
    const long long ns = std::stoll(line.substr(0, comma));
    std::string name = line.substr(comma + 1);
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
    cv::Mat img = cv::imread(dir + "/data/" + name, cv::IMREAD_GRAYSCALE);
    if (img.empty()) return EurocFrames();
    f.t_s.push_back(static_cast<double>(ns) * 1e-9);
    f.images.push_back(img);
    if (max_frames > 0 && static_cast<int>(f.images.size()) >= max_frames) break;
  }
  return f;
}

std::vector<ImuSample> loadEurocImu(double t0_s, double t1_s) {
  std::vector<ImuSample> out;
  std::ifstream csv(eurocMavDir() + "/imu0/data.csv");
  std::string line;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string tok;
    double v[7];
    int k = 0;
    while (k < 7 && std::getline(ss, tok, ',')) v[k++] = std::stod(tok);
    if (k < 7) continue;
    ImuSample s;
    s.t_s = v[0] * 1e-9;
    if (s.t_s < t0_s) continue;
    if (s.t_s > t1_s) break;
    s.gyro_rad_s = Vec3(v[1], v[2], v[3]);
    s.accel_m_s2 = Vec3(v[4], v[5], v[6]);
    out.push_back(s);
  }
  return out;
}

CameraCalibration eurocCalibration() {
  CameraCalibration c;
  std::string err;
  loadEurocCameraYaml(eurocMavDir() + "/cam0/sensor.yaml", &c, &err);
  return c;
}

cv::Mat warpByRotation(const cv::Mat& src, const CameraModel& camera, const Mat3& R_c0_c1, double noise_sigma,
                       unsigned seed, cv::Mat* valid) {
  cv::Mat mapx(src.size(), CV_32FC1), mapy(src.size(), CV_32FC1);
  for (int v = 0; v < src.rows; ++v) {
    for (int u = 0; u < src.cols; ++u) {
      Vec3 ray;
      Eigen::Vector2d px0(-1e6, -1e6);
      if (camera.backProject(Eigen::Vector2d(u, v), &ray)) {
        if (!camera.project(R_c0_c1 * ray, &px0)) px0 = Eigen::Vector2d(-1e6, -1e6);
      }
      mapx.at<float>(v, u) = static_cast<float>(px0.x());
      mapy.at<float>(v, u) = static_cast<float>(px0.y());
    }
  }
  cv::Mat out;
  cv::remap(src, out, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  if (valid) {
    cv::Mat ones(src.size(), CV_8UC1, cv::Scalar(255));
    cv::remap(ones, *valid, mapx, mapy, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  if (noise_sigma > 0.0) {
    cv::Mat noise(src.size(), CV_32FC1);
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
    cv::Mat f;
    out.convertTo(f, CV_32FC1);
    f += noise;
    f.convertTo(out, CV_8UC1);  // saturating
  }
  return out;
}

bool trueWarpedPosition(const CameraModel& camera, const Mat3& R_c0_c1, const cv::Point2f& px0, cv::Point2f* px1) {
  Vec3 ray;
  if (!camera.backProject(Eigen::Vector2d(px0.x, px0.y), &ray)) return false;
  Eigen::Vector2d p;
  if (!camera.project(R_c0_c1.transpose() * ray, &p)) return false;
  *px1 = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
  return camera.inImage(p);
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = p * (v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(v.size() - 1, i + 1);
  return v[i] + (pos - i) * (v[j] - v[i]);
}

}  // namespace test
}  // namespace mono_msckf
