"""The simulator: the PyBullet engine both worlds run and the "real world" built on it.

The engine (world, sensors, control arbitrator, grasp tuning) serves the
belief as well; the ground truth and its perturbation scenarios are the
simulator's alone. Serving a world on the bus is the bus's job
(``architecture.bus.server``).
"""

from forethought.simulator.quiet import quiet_c_output

# Import PyBullet once, quietly, before any module of this package does.
with quiet_c_output():
    import pybullet  # noqa: F401
