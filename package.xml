<?xml version="1.0"?>
<package format="2">
  <name>mono_msckf</name>
  <version>0.1.0</version>
  <description>
    Monocular MSCKF visual-inertial odometry: Hamilton-quaternion error-state EKF with a
    closed-form, fully linear IMU transition, ORB-distance-gated KLT front-end, and static
    initialization. Two nodelets (image processor, filter) and an offline runner over a ROS-free core.
  </description>
  <maintainer email="dev@mono-msckf.invalid">mono_msckf developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>cv_bridge</depend>
  <depend>image_transport</depend>
  <depend>rosbag</depend>
  <depend>eigen</depend>
  <depend>libopencv-dev</depend>
  <depend>suitesparse</depend>
  <depend>boost</depend>
  <depend>yaml-cpp</depend>

  <exec_depend>rviz</exec_depend>
  <exec_depend>rostest</exec_depend>
  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelets.xml"/>
  </export>
</package>
