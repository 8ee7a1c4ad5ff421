"""Closed-loop time simulation of the 7-DOF model with a preview-steer / PI-speed driver
(thesis Sec 4.1.11, Sec 6.3.2)."""

from lsd_ocp.sim.driver import Driver, PathFollower, slip_saturation
from lsd_ocp.sim.simulate import SimResult, Simulator

__all__ = ["Driver", "PathFollower", "SimResult", "Simulator", "slip_saturation"]
