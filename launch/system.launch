<launch>
  <!-- The whole system of the paper's Fig. 1 in simulation: the PyBullet WAM driver, the motion
       planner, perception, the HTN planner and the executive, which runs the strategy on the scenario
       and stops everything when it is done. -->
  <arg name="scenario" default="s1_five_pieces" doc="scenario in config/scenarios/ (s1_five_pieces, s2_ten_pieces, s3_push_required), a file, or random"/>
  <arg name="strategy" default="F" doc="A..F, the strategies of the paper's section VI: A always believe perception; B never believe perception; C examine when necessary; D lowest cost plan; E lowest cost plan with a longer horizon; F simple position-based heuristic"/>
  <arg name="seed" default="0" doc="seed of the camera noise, random layouts and strategies A/B's random order"/>
  <arg name="out" default="$(find dual_arm_htn)/out/run" doc="folder for metrics.json, plan.txt and pictures"/>
  <arg name="executive" default="true" doc="false: bring the system up without running a strategy"/>
  <arg name="required" default="true" doc="the launch ends when the executive ends (false in rostests)"/>

  <param name="/use_sim_time" value="true"/>
  <include file="$(find dual_arm_htn)/launch/inc/description.launch.xml"/>
  <include file="$(find dual_arm_htn)/launch/inc/wam_driver.launch.xml">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="seed" value="$(arg seed)"/>
  </include>
  <include file="$(find dual_arm_htn)/launch/inc/motion_planner.launch.xml"/>
  <include file="$(find dual_arm_htn)/launch/inc/perception.launch.xml"/>
  <include file="$(find dual_arm_htn)/launch/inc/htn_planner.launch.xml"/>
  <include if="$(arg executive)" file="$(find dual_arm_htn)/launch/inc/executive.launch.xml">
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="out" value="$(arg out)"/>
    <arg name="required" value="$(arg required)"/>
  </include>
</launch>
