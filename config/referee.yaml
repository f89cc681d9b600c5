# Parameters of the referee node (scripts/referee): the simulator's side of a run's record and
# pictures. Wall seconds.
startup_timeout: 60.0        # waiting for the driver (sim/world_state, joint_states) at start-up
run_timeout: 3600.0          # the longest a run may take before the referee ends it as not completed
liveness_period: 0.5         # how often the executive is checked to be alive
metrics_wait: 5.0            # after the last progress, how long to wait for the executive's metrics.json
# The arms' trajectory controllers whose results are watched for collisions they reported.
controllers: [picker/arm_controller, catcher/arm_controller]
# The safety invariants' measurement margins (src/dual_arm_htn/sim/safety.py): the tracking of the
# position-controlled joints, measured on published joint states, not a licence to pass a limit.
safety:
  position: 0.001              # rad beyond a joint's position limit
  velocity: 0.02               # fraction of the velocity limit (measured velocity overshoot)
  acceleration: 0.1            # fraction of the acceleration limit (velocity change between samples)
  acceleration_window: 0.05    # s of simulated time at least between the samples it is measured over
