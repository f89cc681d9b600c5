<?xml version="1.0"?>
<!-- The robot description of the whole cell (both WAMs, table, sphere, camera), from the URDF that
     scripts/generate_urdf writes from config/world.yaml, and Debian's robot_state_publisher, which
     publishes every link's TF from it and joint_states (the fixed frames, the camera's among them,
     on /tf_static). -->
<launch>
  <arg name="urdf" default="$(find dual_arm_htn)/urdf/dual_arm_setup.urdf" doc="URDF file of the set-up"/>
  <arg name="publish_frequency" default="50.0"
       doc="Hz at most of the moving links' TF: robot_state_publisher turns each joint_states message into TF, no more often than this (in the messages' time)"/>
  <param name="robot_description" textfile="$(arg urdf)"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <!-- roscpp's XML-RPC server listens on every interface whatever ROS_IP says: this library keeps
         it on the loopback interface while ROS_IP is a loopback address (src/loopback_bind). -->
    <env name="LD_PRELOAD" value="libdual_arm_htn_loopback_bind.so $(optenv LD_PRELOAD)"/>
    <param name="publish_frequency" value="$(arg publish_frequency)"/>
  </node>
</launch>
