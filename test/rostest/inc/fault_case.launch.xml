<launch>
  <!-- One s1 run with F during which the test client kills one node with SIGKILL (its PID from the
       node's own XML-RPC server) at a chosen moment. A respawned node's clients must reconnect and
       the run finish with every piece in and no mistake; the driver's death must end the run at
       once with a record that names it. Each fault_*.test sets the args. -->
  <arg name="victim" doc="the node to kill: motion_planner, perception, htn_planner or wam_driver"/>
  <arg name="when" doc="planning: while the executive plans its first plan; execution: while an arm runs a trajectory"/>
  <arg name="expect" default="finish" doc="finish: the run completes; end: the run ends at once, not completed, the error naming the victim"/>
  <arg name="out" default="$(find dual_arm_htn)/build/test-results/runs/fault_$(arg victim)_$(arg when)" doc="the run's output folder"/>
  <include file="$(find dual_arm_htn)/launch/system.launch">
    <arg name="scenario" value="s1_five_pieces"/>
    <arg name="strategy" value="F"/>
    <arg name="out" value="$(arg out)"/>
    <arg name="required" value="false"/>
  </include>
  <test test-name="fault_$(arg victim)_$(arg when)" pkg="dual_arm_htn" type="test_fault.py"
        time-limit="200.0">
    <param name="timeout" value="180.0"/>
    <param name="victim" value="$(arg victim)"/>
    <param name="when" value="$(arg when)"/>
    <param name="expect" value="$(arg expect)"/>
    <param name="out" value="$(arg out)"/>
  </test>
</launch>
