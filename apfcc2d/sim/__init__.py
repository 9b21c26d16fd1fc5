"""The step loop and its parts: the simulation (sense -> plan -> act), the one module that
touches pymunk (``engine``), obstacle motion, capsules, routes, neighbours, kinematics and
the sensors (``sensors``)."""

from apfcc2d.sim.simulation import Simulation, Step, check_runnable

__all__ = ["Simulation", "Step", "check_runnable"]
