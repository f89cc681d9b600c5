<?xml version="1.0"?>
<!-- The motion planner node (C++: OMPL, KDL, FCL): services motion/compute_ik, motion/plan,
     motion/plan_cartesian, motion/check_state, motion/update_scene. Needs robot_description
     (launch/inc/description.launch.xml). -->
<launch>
  <arg name="params" default="$(find dual_arm_htn)/config/motion_planner.yaml"
       doc="planner parameter file (chains, OMPL planner and time limit, padding, Cartesian steps, IK)"/>
  <arg name="extra_params" default="$(find dual_arm_htn)/config/motion_planner.yaml"
       doc="a second parameter file loaded after params (overrides, e.g. a test's time limit)"/>
  <arg name="respawn" default="true"
       doc="roslaunch starts the node again when it dies (its clients reconnect and give it back what it knew); false: a dead node stays dead"/>
  <arg name="respawn_delay" default="0.5" doc="wall seconds between the node's death and its new start"/>
  <arg name="output" default="log" doc="screen or log"/>
  <arg name="launch_prefix" default=""
       doc="a command the node is started under (a debugger, or a delay in the start-up tests); empty: none"/>
  <arg name="seed" default="0"
       doc="the run's seed (>= 0): with the query, it seeds every random source of a query, so the same query gets the same answer"/>

  <node pkg="dual_arm_htn" type="motion_planner" name="motion_planner" output="$(arg output)" required="false"
        respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)" launch-prefix="$(arg launch_prefix)">
    <!-- roscpp's XML-RPC server listens on every interface whatever ROS_IP says: this library keeps
         it on the loopback interface while ROS_IP is a loopback address (src/loopback_bind). -->
    <env name="LD_PRELOAD" value="libdual_arm_htn_loopback_bind.so $(optenv LD_PRELOAD)"/>
    <rosparam command="load" file="$(arg params)"/>
    <rosparam command="load" file="$(arg extra_params)"/>
    <param name="planner/seed" value="$(arg seed)"/>
    <rosparam command="load" file="$(find dual_arm_htn)/config/joint_limits.yaml"/>
    <rosparam command="load" file="$(find dual_arm_htn)/config/world.yaml" ns="world"/>
    <rosparam command="load" file="$(find dual_arm_htn)/config/puzzle.yaml" ns="puzzle"/>
  </node>
</launch>
