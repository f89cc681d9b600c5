<?xml version="1.0"?>
<!-- The HTN planner node: service htn/plan (dual_arm_htn/HtnPlan). Needs motion_planner and
     perception, and joint_states; reads the kit parameter (the shapes in play) of the namespace it
     is included in on every request. Included by the top-level launch files and the rostests. -->
<launch>
  <arg name="params" default="$(find dual_arm_htn)/config/htn.yaml"
       doc="planner parameter file (examine thresholds, dwell costs, planner parameters)"/>
  <arg name="timeout" default="10.0" doc="wall seconds per service call to motion_planner / perception"/>
  <arg name="startup_timeout" default="60.0" doc="wall seconds to wait for perception's and the motion planner's services before offering htn/plan"/>
  <arg name="reconnect" default="30.0" doc="wall seconds a call waits for a perception or motion planner node that died to be respawned; 0: the call fails at once"/>
  <arg name="respawn" default="true"
       doc="roslaunch starts the node again when it dies (its clients reconnect and give it back what it knew); false: a dead node stays dead"/>
  <arg name="respawn_delay" default="0.5" doc="wall seconds between the node's death and its new start"/>
  <arg name="output" default="log" doc="screen or log"/>

  <node pkg="dual_arm_htn" type="htn_planner" name="htn_planner" output="$(arg output)" required="false" respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)">
    <rosparam command="load" file="$(arg params)"/>
    <param name="timeout" value="$(arg timeout)"/>
    <param name="startup_timeout" value="$(arg startup_timeout)"/>
    <param name="reconnect" value="$(arg reconnect)"/>
  </node>
</launch>
