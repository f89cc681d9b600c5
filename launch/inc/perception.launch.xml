<?xml version="1.0"?>
<!-- The perception node: colour segmentation + XOR shape similarity on the ceiling Kinect, S and P.
     Included by the top-level launch files and the rostests. -->
<launch>
  <arg name="params" default="$(find dual_arm_htn)/config/perception.yaml"
       doc="perception parameter file (HSV ranges, thresholds, timeouts)"/>
  <arg name="image_timeout" default="5.0"
       doc="wall seconds a request waits for an image at least as new as its sim time"/>
  <arg name="use_tf" default="true"
       doc="camera pose from TF (world -> the colour image's frame_id); false: config/world.yaml"/>
  <arg name="camera" default="kinect"
       doc="namespace of the camera's topics rgb/image_raw, depth/image_raw, rgb/camera_info (the simulated Kinect's is kinect; a Kinect driver's usually camera)"/>
  <arg name="depth" default="depth"
       doc="the depth image is CAMERA/DEPTH/image_raw: depth (the simulation's, aligned with the colour image) or depth_registered (a Kinect driver's depth registered to the colour image)"/>
  <arg name="respawn" default="true"
       doc="roslaunch starts the node again when it dies (its clients reconnect and give it back what it knew); false: a dead node stays dead"/>
  <arg name="respawn_delay" default="0.5" doc="wall seconds between the node's death and its new start"/>
  <arg name="output" default="log" doc="screen or log"/>

  <node pkg="dual_arm_htn" type="perception_node" name="perception" output="$(arg output)"
        required="false" respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)">
    <rosparam command="load" file="$(arg params)"/>
    <param name="image_timeout" value="$(arg image_timeout)"/>
    <param name="use_tf" value="$(arg use_tf)"/>
    <remap from="kinect/rgb/image_raw" to="$(arg camera)/rgb/image_raw"/>
    <remap from="kinect/depth/image_raw" to="$(arg camera)/$(arg depth)/image_raw"/>
    <remap from="kinect/rgb/camera_info" to="$(arg camera)/rgb/camera_info"/>
  </node>
</launch>
