<?xml version="1.0"?>
<!-- RViz with the system's display configuration: the cell (RobotModel from robot_description and
     TF), the run's markers (viz/markers: pieces with their belief, the sphere's cavities, the plan's
     tool paths, the step being executed) and the ceiling camera with perception's overlay. Included
     by system.launch when rviz:=true; it needs a display (make demo-rviz gives it a virtual one). -->
<launch>
  <arg name="config" default="$(find dual_arm_htn)/config/dual_arm_htn.rviz" doc="RViz display configuration"/>
  <!-- Not required: closing the RViz window leaves the run going. -->
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(arg config)" output="log" required="false">
    <!-- A roscpp node: its XML-RPC server stays on loopback, as every node's of the system. -->
    <env name="LD_PRELOAD" value="libdual_arm_htn_loopback_bind.so $(optenv LD_PRELOAD)"/>
  </node>
</launch>
