# Parameters of the referee node (scripts/referee): the simulator's side of a run's record and
# pictures. Wall seconds.
startup_timeout: 60.0        # waiting for the driver (sim/world_state, joint_states) at start-up
run_timeout: 3600.0          # the longest a run may take before the referee ends it as not completed
liveness_period: 0.5         # how often the executive is checked to be alive
metrics_wait: 5.0            # after the last progress, how long to wait for the executive's metrics.json
