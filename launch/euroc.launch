<!-- mono_msckf on EuRoC-style input: one nodelet manager with the image processor (front-end) and the
     MSCKF (back-end); zero-copy between them. Run a bag with:
       roslaunch mono_msckf euroc.launch            (add rviz:=true to watch)
       rosbag play V1_01_easy.bag                   (add clock + use_sim_time:=true to run on bag time)
     Topics (in namespace $(arg ns)): features, tracking_image, odom, odom_imu_rate, path, points;
     service $(arg ns)/msckf/reset; diagnostics on /diagnostics; tf world -> imu -> cam0. -->
<launch>
  <arg name="config" default="$(find mono_msckf)/config/euroc.yaml"
       doc="parameter file (calibration, front-end, filter, ROS options; see config/euroc.yaml)"/>
  <arg name="calibration_file" default=""
       doc="optional Kalibr camchain-imucam.yaml (absolute path); replaces the config's camera block"/>
  <arg name="image_topic" default="/cam0/image_raw" doc="camera image (mono8 or 8-bit color)"/>
  <arg name="imu_topic" default="/imu0" doc="sensor_msgs/Imu"/>
  <arg name="ns" default="mono_msckf" doc="namespace of the outputs"/>
  <arg name="manager" default="mono_msckf_manager"/>
  <arg name="num_worker_threads" default="4" doc="nodelet manager worker threads"/>
  <arg name="use_sim_time" default="false" doc="true when playing a bag with --clock"/>
  <arg name="imu_rate_odom" default="false" doc="also publish odom_imu_rate at every IMU sample"/>
  <arg name="rviz" default="false" doc="also start rviz with rviz/mono_msckf.rviz"/>
  <arg name="output" default="screen"/>
  <arg name="launch_prefix" default="" doc="e.g. 'valgrind' or 'gdb -ex run --args' for the manager"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <group ns="$(arg ns)">
    <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="$(arg output)"
          launch-prefix="$(arg launch_prefix)" required="true">
      <param name="num_worker_threads" value="$(arg num_worker_threads)"/>
    </node>

    <node pkg="nodelet" type="nodelet" name="image_processor" output="$(arg output)"
          args="load mono_msckf/ImageProcessorNodelet $(arg manager)" required="true">
      <rosparam command="load" file="$(arg config)"/>
      <param name="camera/kalibr_camchain" value="$(arg calibration_file)"/>
      <remap from="image" to="$(arg image_topic)"/>
      <remap from="imu" to="$(arg imu_topic)"/>
    </node>

    <node pkg="nodelet" type="nodelet" name="msckf" output="$(arg output)"
          args="load mono_msckf/MsckfNodelet $(arg manager)" required="true">
      <rosparam command="load" file="$(arg config)"/>
      <param name="camera/kalibr_camchain" value="$(arg calibration_file)"/>
      <param name="ros/publish_imu_rate_odom" value="$(arg imu_rate_odom)"/>
      <remap from="imu" to="$(arg imu_topic)"/>
    </node>
  </group>

  <include if="$(arg rviz)" file="$(find mono_msckf)/launch/rviz.launch">
    <arg name="ns" value="$(arg ns)"/>
  </include>
</launch>
