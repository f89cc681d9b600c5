<?xml version="1.0"?>
<!-- The referee of a simulated run: scene_before.png at the start; after the executive's last
     htn/progress (or its death) scene_after.png, the simulator's mistake count in metrics.json, the
     metrics line; then it exits, and the launch with it when it is required. Needs the wam_driver
     (sim/world_state, joint_states). -->
<launch>
  <arg name="scenario" doc="the run's scenario (for its local copy of the world)"/>
  <arg name="seed" default="0" doc="the run's seed"/>
  <!-- strategy: the run's, for a record the executive did not write. -->
  <arg name="strategy" doc="A..F, the strategies of the paper's section VI: A always believe perception; B never believe perception; C examine when necessary; D lowest cost plan; E lowest cost plan with a longer horizon; F simple position-based heuristic"/>
  <arg name="out" doc="folder of the run's metrics.json and pictures"/>
  <arg name="required" default="true" doc="stop the whole launch when the referee is done (false in rostests)"/>
  <arg name="output" default="screen" doc="screen or log"/>
  <arg name="name" default="referee" doc="the node's name"/>
  <arg name="executive" default="executive" doc="the executive's node name, watched for its death"/>
  <node pkg="dual_arm_htn" type="referee" name="$(arg name)" output="$(arg output)" required="$(arg required)">
    <rosparam command="load" file="$(find dual_arm_htn)/config/referee.yaml"/>
    <param name="executive" value="$(arg executive)"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="strategy" value="$(arg strategy)"/>
    <param name="out" value="$(arg out)"/>
  </node>
</launch>
