"""The "real world" stand-in: PyBullet ground truth, sensors, actuators, the robot node."""

from forethought.simulator.quiet import quiet_c_output

# Import PyBullet once, quietly, before any module of this package does.
with quiet_c_output():
    import pybullet  # noqa: F401
