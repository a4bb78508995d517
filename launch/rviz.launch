<!-- rviz with the committed mono_msckf view: path, odometry, tf, triangulated points and the
     tracking image. Start it alone next to a running pipeline: roslaunch mono_msckf rviz.launch -->
<launch>
  <arg name="ns" default="mono_msckf" doc="namespace of the pipeline outputs (as in euroc.launch)"/>
  <arg name="config" default="$(find mono_msckf)/rviz/mono_msckf.rviz"/>
  <node pkg="rviz" type="rviz" name="mono_msckf_rviz" args="-d $(arg config)" output="log">
    <remap from="/mono_msckf/odom" to="/$(arg ns)/odom"/>
    <remap from="/mono_msckf/path" to="/$(arg ns)/path"/>
    <remap from="/mono_msckf/points" to="/$(arg ns)/points"/>
    <remap from="/mono_msckf/tracking_image" to="/$(arg ns)/tracking_image"/>
  </node>
</launch>
