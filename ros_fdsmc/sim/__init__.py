"""Reference simulation (no ROS): scenarios, the master-slave loop and batched sweeps."""

from ros_fdsmc.sim.oracle import simulate
from ros_fdsmc.sim.result import RobotTrace, SimResult
from ros_fdsmc.sim.scenario import SCENARIOS, Scenario, build_scenario

__all__ = ["SCENARIOS", "RobotTrace", "Scenario", "SimResult", "build_scenario", "simulate"]
