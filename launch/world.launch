<?xml version="1.0"?>
<!-- The simulated set-up alone: robot description and the PyBullet WAM driver (no planners). -->
<launch>
  <arg name="scenario" default="s1_five_pieces"
       doc="scenario: a name in config/scenarios/ (s1_five_pieces, s2_ten_pieces, s3_push_required), a file, or random"/>
  <arg name="seed" default="0" doc="seed of the random layout and of the camera noise"/>
  <arg name="output" default="screen" doc="screen or log"/>

  <param name="/use_sim_time" value="true"/>
  <include file="$(find dual_arm_htn)/launch/inc/description.launch.xml"/>
  <include file="$(find dual_arm_htn)/launch/inc/wam_driver.launch.xml">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="output" value="$(arg output)"/>
  </include>
</launch>
