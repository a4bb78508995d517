#include "mono_msckf/ros/sequence_reader.h"

#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/image_encodings.h>

#include "mono_msckf/ros/conversions.h"
#include "mono_msckf/ros/png_gray.h"

namespace mono_msckf {

double nsToSec(std::int64_t t_ns) {
  const std::int64_t sec = t_ns / 1000000000LL;
  const std::int64_t nsec = t_ns % 1000000000LL;
  return static_cast<double>(static_cast<std::uint32_t>(sec)) + 1e-9 * static_cast<double>(static_cast<std::uint32_t>(nsec));
}

namespace {

bool isDir(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// Splits a CSV line on commas, trimming spaces; lines starting with '#' are headers.
std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return out;
}

class AslReader : public SequenceReader {
 public:
  bool open(const std::string& root, std::string* error) {
    root_ = root;
    const std::string imu_csv = root + "/mav0/imu0/data.csv";
    const std::string cam_csv = root + "/mav0/cam0/data.csv";
    std::ifstream imu(imu_csv);
    if (!imu) return fail(error, "cannot open " + imu_csv);
    std::string line;
    std::size_t n = 0;
    while (std::getline(imu, line)) {
      ++n;
      if (line.empty() || line[0] == '#') continue;
      const auto c = splitCsv(line);
      ImuSample s;
      try {
        if (c.size() < 7) throw std::invalid_argument("columns");
        s.t_s = nsToSec(std::stoll(c[0]));
        s.gyro_rad_s = Vec3(std::stod(c[1]), std::stod(c[2]), std::stod(c[3]));
        s.accel_m_s2 = Vec3(std::stod(c[4]), std::stod(c[5]), std::stod(c[6]));
      } catch (const std::exception&) {
        return fail(error, imu_csv + ":" + std::to_string(n) + ": expected 'timestamp_ns,wx,wy,wz,ax,ay,az'");
      }
      imu_.push_back(s);
    }
    std::ifstream cam(cam_csv);
    if (!cam) return fail(error, "cannot open " + cam_csv);
    n = 0;
    while (std::getline(cam, line)) {
      ++n;
      if (line.empty() || line[0] == '#') continue;
      const auto c = splitCsv(line);
      try {
        if (c.size() < 2) throw std::invalid_argument("columns");
        frames_.emplace_back(std::stoll(c[0]), c[1]);
      } catch (const std::exception&) {
        return fail(error, cam_csv + ":" + std::to_string(n) + ": expected 'timestamp_ns,filename'");
      }
    }
    std::stable_sort(frames_.begin(), frames_.end(),
                     [](const Frame& a, const Frame& b) { return a.first < b.first; });
    return true;
  }

  const std::vector<ImuSample>& imu() const override { return imu_; }
  std::size_t numImages() const override { return frames_.size(); }
  bool next(double* t_s, cv::Mat* gray, std::string* warning) override {
    warning->clear();
    if (next_ >= frames_.size()) return false;
    const Frame& f = frames_[next_++];
    *t_s = nsToSec(f.first);
    const std::string path = root_ + "/mav0/cam0/data/" + f.second;
    if (!png_.decodeFile(path, gray)) *gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (gray->empty()) *warning = "cannot read image " + path;
    return true;
  }
  std::string describe() const override { return "ASL folder " + root_; }

 private:
  using Frame = std::pair<std::int64_t, std::string>;
  static bool fail(std::string* error, const std::string& msg) {
    *error = msg;
    return false;
  }
  std::string root_;
  std::vector<ImuSample> imu_;
  std::vector<Frame> frames_;
  PngGrayDecoder png_;  // the common case; anything else goes through cv::imread
  std::size_t next_ = 0;
};

// Reads what it can of a bag: a message that cannot be read (a corrupt chunk, a bad record) ends
// that stream there, with the position in error(); what came before is still used.
class BagReader : public SequenceReader {
 public:
  bool open(const std::string& path, const std::string& image_topic, const std::string& imu_topic,
            std::string* error) {
    path_ = path;
    try {
      bag_.open(path, rosbag::bagmode::Read);
    } catch (const std::exception& e) {
      *error = "cannot open bag " + path + ": " + e.what() +
               " (truncated or never closed? `rosbag reindex` repairs an unindexed bag)";
      return false;
    }
    readImu(imu_topic);
    readFrameIndex(image_topic);
    if (imu_.empty()) {
      *error = "bag " + path + " has no readable sensor_msgs/Imu on " + imu_topic + (error_.empty() ? "" : ": " + error_);
      return false;
    }
    if (frames_.empty()) {
      *error = "bag " + path + " has no readable sensor_msgs/Image or CompressedImage on " + image_topic +
               (error_.empty() ? "" : ": " + error_);
      return false;
    }
    return true;
  }

  const std::vector<ImuSample>& imu() const override { return imu_; }
  std::size_t numImages() const override { return order_.size(); }
  std::string error() const override { return error_; }

  // Frames in header-stamp order, whatever the record order (a driver or a merge can record them
  // out of order; the filter needs them in time order).
  bool next(double* t_s, cv::Mat* gray, std::string* warning) override {
    warning->clear();
    if (next_ >= order_.size()) return false;
    const std::size_t k = order_[next_++];
    *t_s = frames_[k].t_s;
    try {
      decode(frames_[k].msg, *t_s, gray, warning);
    } catch (const std::exception& e) {
      // Past the index, a record that cannot be read: the rest of the bag is not trusted.
      noteError("image message " + std::to_string(k + 1) + " of " + std::to_string(frames_.size()) + " (stamp " +
                std::to_string(*t_s) + " s)", e.what());
      next_ = order_.size();
      return false;
    }
    return true;
  }
  std::string describe() const override {
    if (reordered_ == 0) return "bag " + path_;
    return "bag " + path_ + " (" + std::to_string(reordered_) +
           " images recorded out of stamp order: read in stamp order)";
  }

 private:
  struct FrameRef {
    double t_s;
    rosbag::MessageInstance msg;
  };

  void noteError(const std::string& where, const std::string& what) {
    if (error_.empty()) error_ = "bag " + path_ + ": " + where + " unreadable (" + what + ")";
  }

  void readImu(const std::string& topic) {
    std::size_t n = 0;
    try {
      rosbag::View view(bag_, rosbag::TopicQuery(topic));
      for (const rosbag::MessageInstance& m : view) {
        ++n;
        sensor_msgs::Imu::ConstPtr msg = m.instantiate<sensor_msgs::Imu>();
        if (msg) imu_.push_back(imuFromMsg(*msg));
      }
    } catch (const std::exception& e) {
      noteError("IMU message " + std::to_string(n) + " on " + topic + " (after stamp " +
                    (imu_.empty() ? std::string("none") : std::to_string(imu_.back().t_s)) + " s)",
                e.what());
    }
  }

  void readFrameIndex(const std::string& topic) {
    std::size_t n = 0;
    try {
      view_.reset(new rosbag::View(bag_, rosbag::TopicQuery(topic)));
      for (const rosbag::MessageInstance& m : *view_) {
        ++n;
        double t = 0.0;
        if (!headerStamp(m, &t)) continue;
        frames_.push_back({t, m});
      }
    } catch (const std::exception& e) {
      noteError("image message " + std::to_string(n) + " on " + topic, e.what());
    }
    order_.resize(frames_.size());
    for (std::size_t i = 0; i < order_.size(); ++i) order_[i] = i;
    std::stable_sort(order_.begin(), order_.end(),
                     [this](std::size_t a, std::size_t b) { return frames_[a].t_s < frames_[b].t_s; });
    for (std::size_t i = 0; i < order_.size(); ++i) reordered_ += order_[i] != i;
  }

  static bool headerStamp(const rosbag::MessageInstance& m, double* t) {
    if (m.getDataType() == "sensor_msgs/Image") {
      sensor_msgs::Image::ConstPtr msg = m.instantiate<sensor_msgs::Image>();
      if (msg) *t = msg->header.stamp.toSec();
      return msg != nullptr;
    }
    if (m.getDataType() == "sensor_msgs/CompressedImage") {
      sensor_msgs::CompressedImage::ConstPtr msg = m.instantiate<sensor_msgs::CompressedImage>();
      if (msg) *t = msg->header.stamp.toSec();
      return msg != nullptr;
    }
    return false;
  }

  static void decode(const rosbag::MessageInstance& m, double t_s, cv::Mat* gray, std::string* warning) {
    gray->release();
    if (m.getDataType() == "sensor_msgs/Image") {
      sensor_msgs::Image::ConstPtr msg = m.instantiate<sensor_msgs::Image>();
      std::string why;
      cv_bridge::CvImageConstPtr img = grayFromImageMsg(msg, &why);
      if (img) *gray = img->image.clone();  // the shared mono8 view dies with img
      else *warning = "image at " + std::to_string(t_s) + " " + why + ": dropped";
      return;
    }
    sensor_msgs::CompressedImage::ConstPtr msg = m.instantiate<sensor_msgs::CompressedImage>();
    if (!msg->data.empty()) *gray = cv::imdecode(msg->data, cv::IMREAD_GRAYSCALE);
    if (gray->empty()) *warning = "compressed image at " + std::to_string(t_s) + " could not be decoded";
  }

  std::string path_;
  rosbag::Bag bag_;
  std::unique_ptr<rosbag::View> view_;  // owns what the MessageInstances of frames_ point into
  std::vector<ImuSample> imu_;
  std::vector<FrameRef> frames_;       // record order
  std::vector<std::size_t> order_;     // indices into frames_, header-stamp order
  std::size_t next_ = 0;
  std::size_t reordered_ = 0;
  std::string error_;
};

}  // namespace

std::unique_ptr<SequenceReader> openSequence(const std::string& path, const std::string& image_topic,
                                             const std::string& imu_topic, std::string* error) {
  if (isDir(path)) {
    if (!isDir(path + "/mav0")) {
      *error = path + " is a directory without mav0/: not an EuRoC ASL folder";
      return nullptr;
    }
    std::unique_ptr<AslReader> r(new AslReader);
    if (!r->open(path, error)) return nullptr;
    return r;  // implicit move to the base pointer
  }
  std::unique_ptr<BagReader> r(new BagReader);
  if (!r->open(path, image_topic, imu_topic, error)) return nullptr;
  return r;  // implicit move to the base pointer
}

}  // namespace mono_msckf
