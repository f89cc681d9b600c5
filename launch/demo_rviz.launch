<launch>
  <!-- make demo-rviz: the system with RViz (on the display DISPLAY names; make demo-rviz gives it a
       virtual one) and the rviz_screenshots node, which writes pictures of the RViz window into
       `out` at the first observation, during a dual-arm move, at a close examination and at the
       end, then ends the launch. The executive's observations go through rviz_screenshots, which
       serves them once RViz is up: the run starts when RViz can show it. -->
  <arg name="scenario" default="s1_five_pieces" doc="scenario in config/scenarios/, a file, or random"/>
  <arg name="strategy" default="F" doc="A..F, the strategies of the paper's section VI: A always believe perception; B never believe perception; C examine when necessary; D lowest cost plan; E lowest cost plan with a longer horizon; F simple position-based heuristic"/>
  <arg name="seed" default="0" doc="seed of the camera noise, random layouts and strategies A/B's random order"/>
  <arg name="out" doc="folder for the screenshots and the run's metrics.json, plan.txt and pictures"/>

  <include file="$(find dual_arm_htn)/launch/system.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="rviz" value="true"/>
    <arg name="executive" value="false"/>
    <!-- The driver referees the run of the executive below (scene pictures, the record). -->
    <arg name="referee" value="true"/>
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="out" value="$(arg out)"/>
  </include>
  <!-- The simulated robot moves in real time, as a robot to be watched (and photographed) does. -->
  <param name="wam_driver/driver/realtime_factor" value="1.0"/>
  <group>
    <remap from="perception/observe" to="rviz_screenshots/observe"/>
    <include file="$(find dual_arm_htn)/launch/inc/executive.launch.xml">
      <arg name="strategy" value="$(arg strategy)"/>
      <arg name="scenario" value="$(arg scenario)"/>
      <arg name="seed" value="$(arg seed)"/>
      <arg name="out" value="$(arg out)"/>
      <!-- The run's end does not end the launch: the last screenshot does. -->
      <arg name="required" value="false"/>
    </include>
  </group>
  <node pkg="dual_arm_htn" type="rviz_screenshots" name="rviz_screenshots" output="screen" required="true">
    <param name="out" value="$(arg out)"/>
    <!-- After the last picture, wait for the driver to finish the run's record before ending. -->
    <param name="wait_for" value="$(arg out)/metrics.json"/>
  </node>
</launch>
