# Parameters of the simulator's referee of a run (src/dual_arm_htn/ros/sim_referee.py), a part of
# the wam_driver node, loaded into its ~referee namespace: the scene pictures, the safety verdict and
# the simulator's mistake count in the run's metrics.json. Wall seconds.
startup_timeout: 60.0        # an executive not registered within this after start-up counts as dead
liveness_period: 0.5         # how often the executive is checked to be alive (when roslaunch does not
                             # end the run at its death: rostests, demo_rviz.launch)
metrics_wait: 5.0            # after the last progress, how long to wait for the executive's metrics.json
# The safety invariants' measurement margins (src/dual_arm_htn/sim/safety.py): the tracking of the
# position-controlled joints, measured on published joint states, not a licence to pass a limit.
safety:
  position: 0.001              # rad beyond a joint's position limit
  velocity: 0.02               # fraction of the velocity limit (measured velocity overshoot)
  acceleration: 0.1            # fraction of the acceleration limit (velocity change between samples)
  acceleration_window: 0.05    # s of simulated time at least between the samples it is measured over
