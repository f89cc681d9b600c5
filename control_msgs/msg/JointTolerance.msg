# How far a joint may be from its setpoint (position, velocity, acceleration).
# 0 means "unspecified: the controller's default"; -1 means "no limit" (the default is erased).
string name
float64 position  # rad (revolute) or m (prismatic)
float64 velocity  # rad/s or m/s
float64 acceleration  # rad/s^2 or m/s^2
