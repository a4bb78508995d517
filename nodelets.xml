<library path="lib/libmono_msckf_nodelets">
  <class name="mono_msckf/ImageProcessorNodelet" type="mono_msckf::ImageProcessorNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Front-end: camera image + IMU in, tracked features (mono_msckf/ImageFeatures) on `features` and a
      debug image on `tracking_image` (only when subscribed).
    </description>
  </class>
  <class name="mono_msckf/MsckfNodelet" type="mono_msckf::MsckfNodelet" base_class_type="nodelet::Nodelet">
    <description>
      Back-end: IMU + features in, MSCKF estimate out: odom (nav_msgs/Odometry), path, points
      (sensor_msgs/PointCloud2), tf world->imu->camera, diagnostics, and a `reset` service.
    </description>
  </class>
</library>
