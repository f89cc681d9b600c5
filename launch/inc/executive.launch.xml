<launch>
  <arg name="strategy" doc="A..F, the strategies of the paper's section VI: A always believe perception; B never believe perception; C examine when necessary; D lowest cost plan; E lowest cost plan with a longer horizon; F simple position-based heuristic"/>
  <arg name="scenario" doc="scenario name in config/scenarios/ or a file"/>
  <arg name="seed" default="0" doc="seed of the layout, the camera noise and of strategies A/B's random order"/>
  <arg name="out" doc="folder for metrics.json, plan.txt and the pictures"/>
  <arg name="order" default="" doc="blob ids, comma-separated, in the order the pieces are handled (an evaluation tool: the best order of a scenario); empty: the strategy chooses"/>
  <arg name="required" default="true" doc="stop the whole launch when the run is over (false in rostests)"/>
  <arg name="camera" default="kinect"
       doc="namespace of the camera's topics (its depth image and rgb/camera_info: whether a spot of the table is in view)"/>
  <arg name="depth" default="depth" doc="the depth image is CAMERA/DEPTH/image_raw (depth or depth_registered)"/>
  <node pkg="dual_arm_htn" type="executive" name="executive" output="screen" required="$(arg required)">
    <rosparam command="load" file="$(find dual_arm_htn)/config/executive.yaml"/>
    <param name="strategy" value="$(arg strategy)"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="out" value="$(arg out)"/>
    <param name="order" type="str" value="$(arg order)"/>
    <remap from="kinect/depth/image_raw" to="$(arg camera)/$(arg depth)/image_raw"/>
    <remap from="kinect/rgb/camera_info" to="$(arg camera)/rgb/camera_info"/>
  </node>
</launch>
