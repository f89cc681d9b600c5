<?xml version="1.0"?>
<!-- The simulated WAM driver (PyBullet, DIRECT): both arms' trajectory controllers, the gripper's,
     the ceiling Kinect, joint_states, /clock. The robot is the robot_description parameter
     (launch/inc/description.launch.xml). Included by the top-level launch files and the rostests.
     With out set it is also the run's referee (config/referee.yaml): scene_before.png at the start;
     the safety invariants on every joint state it publishes; after the executive's last
     htn/progress (or its death, or when roslaunch stops it) scene_after.png and the simulator's
     mistake count and safety verdict in out/metrics.json, printed as the final metrics line. -->
<launch>
  <arg name="scenario" default="s1_five_pieces"
       doc="scenario at start-up: a name in config/scenarios/, a file, or random"/>
  <arg name="seed" default="0" doc="seed of the random layout and of the camera noise"/>
  <arg name="params" default="$(find dual_arm_htn)/config/sim.yaml"
       doc="simulation parameter file (physics, control, gripper, insertion, camera noise, driver)"/>
  <arg name="extra_params" default="$(find dual_arm_htn)/config/sim.yaml"
       doc="a second parameter file loaded after params (overrides, e.g. a test's camera noise)"/>
  <arg name="required" default="true"
       doc="the driver's death ends the launch at once; false when an executive ends the run with its record (the driver is the robot: it is never respawned)"/>
  <arg name="output" default="log" doc="screen or log (screen for a run: the final metrics line is printed)"/>
  <arg name="out" default="" doc="folder of the run's metrics.json and scene pictures: the driver referees that run; empty: no run"/>
  <!-- strategy: the run's, for its record and the safety verdict (C-F may make no mistake). -->
  <arg name="strategy" default="" doc="A..F, the strategies of the paper's section VI: A always believe perception; B never believe perception; C examine when necessary; D lowest cost plan; E lowest cost plan with a longer horizon; F simple position-based heuristic"/>
  <arg name="executive" default="executive" doc="the run's executive node, watched for its death"/>
  <arg name="launch_prefix" default=""
       doc="a command the node is started under (a debugger, or a delay in the start-up tests); empty: none"/>

  <node pkg="dual_arm_htn" type="wam_driver" name="wam_driver" output="$(arg output)" required="$(arg required)"
        launch-prefix="$(arg launch_prefix)">
    <rosparam command="load" file="$(arg params)"/>
    <rosparam command="load" file="$(arg extra_params)"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <rosparam command="load" ns="referee" file="$(find dual_arm_htn)/config/referee.yaml"/>
    <param name="referee/out" value="$(arg out)"/>
    <param name="referee/strategy" value="$(arg strategy)"/>
    <param name="referee/executive" value="$(arg executive)"/>
  </node>
</launch>
