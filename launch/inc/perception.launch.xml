<?xml version="1.0"?>
<!-- The perception node: colour segmentation + XOR shape similarity on the ceiling Kinect, S and P.
     Included by the top-level launch files and the rostests. -->
<launch>
  <arg name="params" default="$(find dual_arm_htn)/config/perception.yaml"
       doc="perception parameter file (HSV ranges, thresholds, timeouts)"/>
  <arg name="image_timeout" default="5.0"
       doc="wall seconds a request waits for an image at least as new as its sim time"/>
  <arg name="use_tf" default="true"
       doc="camera pose from TF (world -> kinect_rgb_optical_frame); false: config/world.yaml"/>
  <arg name="output" default="log" doc="screen or log"/>

  <node pkg="dual_arm_htn" type="perception_node" name="perception" output="$(arg output)"
        required="false">
    <rosparam command="load" file="$(arg params)"/>
    <param name="image_timeout" value="$(arg image_timeout)"/>
    <param name="use_tf" value="$(arg use_tf)"/>
  </node>
</launch>
