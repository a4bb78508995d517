// Message conversions that must never throw or read past a buffer: time stamps out of ros::Time's
// range, malformed images.
#include <gtest/gtest.h>

#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include "mono_msckf/ros/conversions.h"

using namespace mono_msckf;

TEST(Conversions, TimeOutOfRosRangeIsClampedNotThrown) {
  EXPECT_NO_THROW(toRosTime(-0.004));  // a sub-second stamp minus a 5 ms time shift
  EXPECT_EQ(toRosTime(-0.004), ros::Time(0, 0));
  EXPECT_EQ(toRosTime(std::nan("")), ros::Time(0, 0));
  EXPECT_NO_THROW(toRosTime(1e12));
  EXPECT_EQ(toRosTime(1e12).sec, 4294967295u);
  EXPECT_NEAR(toRosTime(1403715273.262142).toSec(), 1403715273.262142, 1e-6);
}

namespace {
sensor_msgs::ImagePtr image(const std::string& encoding, unsigned w, unsigned h, unsigned step, std::size_t bytes) {
  sensor_msgs::ImagePtr m(new sensor_msgs::Image);
  m->encoding = encoding;
  m->width = w;
  m->height = h;
  m->step = step;
  m->data.assign(bytes, 100);
  return m;
}
}  // namespace

TEST(Conversions, GrayImageOnlyFromWellFormedEightBitMessages) {
  std::string why;
  cv_bridge::CvImageConstPtr ok = grayFromImageMsg(image("mono8", 752, 480, 752, 752 * 480), &why);
  ASSERT_TRUE(ok) << why;
  EXPECT_EQ(ok->image.cols, 752);
  EXPECT_TRUE(grayFromImageMsg(image("bgr8", 64, 48, 64 * 3, 64 * 48 * 3), &why)) << why;
  EXPECT_FALSE(grayFromImageMsg(image("mono8", 752, 480, 752, 752 * 240), &why));  // truncated
  EXPECT_NE(why.find("is malformed"), std::string::npos) << why;
  EXPECT_FALSE(grayFromImageMsg(image("mono8", 0, 0, 0, 0), &why));  // zero size
  EXPECT_FALSE(grayFromImageMsg(image("mono8", 752, 480, 100, 752 * 480), &why));  // step < width
  EXPECT_FALSE(grayFromImageMsg(image("16UC1", 64, 48, 128, 128 * 48), &why));
  EXPECT_NE(why.find("encoding '16UC1'"), std::string::npos) << why;
  EXPECT_FALSE(grayFromImageMsg(image("32FC1", 64, 48, 256, 256 * 48), &why));
}

TEST(Conversions, PointCloudOfNoPointsIsEmptyNotUndefined) {
  // The filter's first frames have no triangulated points; building iterators over the empty cloud
  // was undefined behaviour (UBSan stopped the nodelet manager in the ASan rostest).
  sensor_msgs::PointCloud2 cloud;
  pointsToCloud({}, 12.5, "world", &cloud);
  EXPECT_EQ(cloud.width, 0u);
  EXPECT_EQ(cloud.height, 1u);
  EXPECT_TRUE(cloud.data.empty());
  ASSERT_EQ(cloud.fields.size(), 3u);
  EXPECT_EQ(cloud.header.frame_id, "world");
  const std::vector<Vec3> points = {Vec3(1.0, 2.0, 3.0), Vec3(-4.5, 0.25, 8.0)};
  pointsToCloud(points, 12.5, "world", &cloud);
  ASSERT_EQ(cloud.width, 2u);
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  for (const Vec3& p : points) {
    EXPECT_FLOAT_EQ(*x, static_cast<float>(p.x()));
    EXPECT_FLOAT_EQ(*y, static_cast<float>(p.y()));
    EXPECT_FLOAT_EQ(*z, static_cast<float>(p.z()));
    ++x;
    ++y;
    ++z;
  }
}
