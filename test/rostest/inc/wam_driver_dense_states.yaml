# The wam_driver for wam_driver_controllers.test: joint states every 5 wall ms while the robot
# moves (config/sim.yaml: 40 ms), so that a motion's start can be read off them to a few ms.
driver:
  state_period: 0.005
