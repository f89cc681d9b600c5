<launch>
  <!-- One whole-system run for a rostest: the system with its executive (not required, so that the
       test client outlives it) and the client that checks the run. Each system_*.test sets the args. -->
  <arg name="scenario" doc="scenario of the run"/>
  <arg name="strategy" doc="A..F"/>
  <arg name="seed" default="0" doc="seed of the camera noise and of A/B's random order"/>
  <arg name="max_mistakes" default="0" doc="most mistakes allowed"/>
  <arg name="min_mistakes" default="0" doc="fewest mistakes expected"/>
  <arg name="min_replans" default="0" doc="fewest re-plans expected"/>
  <arg name="expect_ops" default="[]" doc="YAML list of operators the executed plans must contain"/>
  <arg name="replan_because" default="" doc="text that some re-plan's reason must contain (empty: any)"/>
  <arg name="case" default="$(arg scenario)_$(arg strategy)" doc="name of the test case"/>
  <arg name="out" default="$(find dual_arm_htn)/build/test-results/runs/$(arg scenario)_$(arg strategy)_$(arg seed)" doc="the executive's output folder"/>
  <include file="$(find dual_arm_htn)/launch/system.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="out" value="$(arg out)"/>
    <arg name="required" value="false"/>
  </include>
  <test test-name="system_$(arg case)" pkg="dual_arm_htn" type="test_system.py"
        time-limit="280.0">
    <param name="timeout" value="260.0"/>
    <param name="out" value="$(arg out)"/>
    <param name="strategy" value="$(arg strategy)"/>
    <param name="max_mistakes" value="$(arg max_mistakes)"/>
    <param name="min_mistakes" value="$(arg min_mistakes)"/>
    <param name="min_replans" value="$(arg min_replans)"/>
    <param name="replan_because" value="$(arg replan_because)"/>
    <rosparam param="expect_ops" subst_value="true">$(arg expect_ops)</rosparam>
  </test>
</launch>
