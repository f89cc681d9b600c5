<launch>
  <!-- make demo-rviz: the system with RViz (on the display DISPLAY names; make demo-rviz gives it a
       virtual one) and the rviz_screenshots node, which writes pictures of the RViz window into
       `out` at the first observation, during a dual-arm move, at a close examination and at the
       end, then ends the launch. -->
  <arg name="scenario" default="s1_five_pieces" doc="scenario in config/scenarios/, a file, or random"/>
  <arg name="strategy" default="F" doc="A..F, the strategies of the paper's section VI"/>
  <arg name="seed" default="0" doc="seed of the camera noise, random layouts and strategies A/B's random order"/>
  <arg name="out" doc="folder for the screenshots and the run's metrics.json, plan.txt and pictures"/>

  <include file="$(find dual_arm_htn)/launch/system.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="out" value="$(arg out)"/>
    <arg name="rviz" value="true"/>
    <!-- The run's end does not end the launch: the last screenshot does. -->
    <arg name="required" value="false"/>
  </include>
  <node pkg="dual_arm_htn" type="rviz_screenshots" name="rviz_screenshots" output="screen" required="true">
    <param name="out" value="$(arg out)"/>
  </node>
</launch>
