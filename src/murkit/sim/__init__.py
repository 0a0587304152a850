"""Simulation of morphologies: integrators, the running simulation, results (spec 02)."""

from murkit.sim.energy import EnergyBalance
from murkit.sim.inputs import ModuleInput
from murkit.sim.numerical_faults import Fault
from murkit.sim.run import simulate
from murkit.sim.simulation import Event, SimOptions, Simulation
from murkit.sim.trajectory import Trajectory

__all__ = [
    "EnergyBalance",
    "Event",
    "Fault",
    "ModuleInput",
    "SimOptions",
    "Simulation",
    "Trajectory",
    "simulate",
]
