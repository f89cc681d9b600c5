<?xml version="1.0"?>
<!-- The robot description of the whole set-up (both WAMs, table, sphere, camera), from the URDF that
     scripts/generate_urdf writes from config/world.yaml. -->
<launch>
  <arg name="urdf" default="$(find dual_arm_htn)/urdf/dual_arm_setup.urdf" doc="URDF file of the set-up"/>
  <param name="robot_description" textfile="$(arg urdf)"/>
</launch>
