"""Simulation of morphologies: integrators, the running simulation, results (spec 02)."""

from murkit.sim.inputs import ModuleInput
from murkit.sim.simulation import Event, SimOptions, Simulation, simulate
from murkit.sim.trajectory import Trajectory

__all__ = ["Event", "ModuleInput", "SimOptions", "Simulation", "Trajectory", "simulate"]
