# Joint velocity and acceleration limits used to time-parameterise every planned trajectory
# (MoveIt's joint_limits.yaml layout). Position limits come from the URDF.
# The one source of these limits: the motion planner loads this file as its parameters;
# dual_arm_htn.wam.joint_limits() reads it for the URDF's velocity limits (make urdf), the
# simulator's safety check (the referee's verdict) and the executive's wrist turn. Every joint of
# both arms needs both limits (test/unit/test_joint_limits.py checks that the readers agree).
# The Barrett WAM can move faster (its manual allows about 2-3 rad/s on the shoulder), but the
# set-up runs both arms at a uniform, conservative 1.0 rad/s and 1.0 rad/s^2 per joint so that the
# execution times (the HTN's costs) are comparable across joints and arms.
joint_limits:
  picker_joint_1: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  picker_joint_2: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  picker_joint_3: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  picker_joint_4: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  picker_joint_5: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  picker_joint_6: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  picker_joint_7: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  catcher_joint_1: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  catcher_joint_2: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  catcher_joint_3: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  catcher_joint_4: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  catcher_joint_5: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  catcher_joint_6: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
  catcher_joint_7: {has_velocity_limits: true, max_velocity: 1.0, has_acceleration_limits: true, max_acceleration: 1.0}
