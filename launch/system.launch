<launch>
  <!-- The whole system of the paper's Fig. 1: the robot description, the motion planner, perception,
       the HTN planner and the executive, which runs the strategy and ends the launch when it is done.
       sim:=true (the default) adds the simulated cell: the PyBullet WAM driver (both arms' trajectory
       controllers, the gripper action, joint_states, the ceiling Kinect, /clock). sim:=false expects a
       real cell to provide those (README, "On a real cell"). -->
  <arg name="sim" default="true"
       doc="true: the simulated cell (PyBullet WAM driver, simulated time); false: a real cell provides the controllers, the gripper action, joint_states and the camera, on wall-clock time"/>
  <arg name="scenario" default="s1_five_pieces" doc="scenario in config/scenarios/ (s1_five_pieces, s2_ten_pieces, s3_push_required), a file, or random"/>
  <arg name="strategy" default="F" doc="A..F, the strategies of the paper's section VI: A always believe perception; B never believe perception; C examine when necessary; D lowest cost plan; E lowest cost plan with a longer horizon; F simple position-based heuristic"/>
  <arg name="seed" default="0" doc="seed of the camera noise, random layouts and strategies A/B's random order"/>
  <arg name="order" default="" doc="the executive handles the pieces in this order (blob ids, comma-separated): an evaluation tool for the best order of a scenario; empty: the strategy chooses"/>
  <arg name="out" default="$(eval optenv('ROS_HOME', env('HOME') + '/.ros') + '/dual_arm_htn/run')"
       doc="folder for metrics.json, plan.txt and pictures (default: dual_arm_htn/run in ROS_HOME, ~/.ros unless set)"/>
  <arg name="executive" default="true" doc="false: bring the system up without running a strategy"/>
  <arg name="required" default="true" doc="the launch ends when the run is over (the executive ends; in simulation the driver then finishes the run's record); false in rostests"/>
  <arg name="referee" default="$(arg executive)" doc="in simulation, the driver referees the run in out (scene pictures, the simulator's mistakes and the safety verdict in metrics.json); true when a run is made (by the executive of this launch or one started beside it)"/>
  <arg name="kit" default=""
       doc="the shapes in play, as the user tells the robot which puzzle it faces: a YAML list ([circle, hexagon]) or comma-separated names; empty: in simulation the scenario's shapes (scripts/scenario_kit), on a real cell every shape of the puzzle"/>
  <arg name="urdf" default="$(find dual_arm_htn)/urdf/dual_arm_setup.urdf"
       doc="URDF of the whole cell (arms, table, sphere, camera): on a real cell, with the camera's calibrated pose"/>
  <arg name="camera" default="kinect"
       doc="namespace of the Kinect-style camera driver (rgb/image_raw, rgb/camera_info and the depth image under it); the simulated one is kinect"/>
  <arg name="rviz" default="false"
       doc="true: RViz with config/dual_arm_htn.rviz (the robot, the run's markers, the ceiling camera with perception's overlay); needs a display and the rviz package"/>
  <arg name="depth" default="depth"
       doc="the camera's depth image is CAMERA/DEPTH/image_raw: depth (the simulation's, aligned with the colour image) or depth_registered (a Kinect driver's depth registered to the colour image)"/>

  <!-- Simulated time comes from the driver's /clock; a real cell runs on the wall clock. -->
  <param name="/use_sim_time" value="$(arg sim)"/>
  <!-- The kit: one parameter of the launch namespace, read by the executive and htn_planner. -->
  <rosparam if="$(eval kit != '')" param="kit" subst_value="true">$(arg kit)</rosparam>
  <!-- In simulation the kit is the scenario's shapes unless kit:= says otherwise. -->
  <param if="$(eval sim and kit == '')" name="kit"
         command="$(find dual_arm_htn)/scripts/scenario_kit $(arg scenario) $(arg seed)"/>
  <include file="$(find dual_arm_htn)/launch/inc/description.launch.xml">
    <arg name="urdf" value="$(arg urdf)"/>
  </include>
  <include if="$(arg sim)" file="$(find dual_arm_htn)/launch/inc/wam_driver.launch.xml">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="seed" value="$(arg seed)"/>
    <!-- With a run, its death ends the run: the executive writes why, then ends it. -->
    <arg name="required" value="$(eval not executive)"/>
    <arg name="out" value="$(eval out if referee else '')"/>
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="output" value="$(eval 'screen' if referee else 'log')"/>
  </include>
  <include file="$(find dual_arm_htn)/launch/inc/motion_planner.launch.xml">
    <arg name="seed" value="$(arg seed)"/>
  </include>
  <include file="$(find dual_arm_htn)/launch/inc/perception.launch.xml">
    <arg name="camera" value="$(arg camera)"/>
    <arg name="depth" value="$(arg depth)"/>
  </include>
  <include file="$(find dual_arm_htn)/launch/inc/htn_planner.launch.xml"/>
  <include if="$(arg rviz)" file="$(find dual_arm_htn)/launch/inc/rviz.launch.xml"/>
  <include if="$(arg executive)" file="$(find dual_arm_htn)/launch/inc/executive.launch.xml">
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="out" value="$(arg out)"/>
    <arg name="order" value="$(arg order)"/>
    <!-- Its end ends the launch, as on a real cell (in simulation roslaunch then stops the driver,
         which finishes the record first). -->
    <arg name="required" value="$(arg required)"/>
    <arg name="camera" value="$(arg camera)"/>
    <arg name="depth" value="$(arg depth)"/>
  </include>
</launch>
