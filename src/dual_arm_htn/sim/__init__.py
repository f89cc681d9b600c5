"""The simulated world: the URDF model, scenarios and the PyBullet set-up."""
