"""Propulsion (spec 03): thruster chain PWM -> shaft speed -> thrust, geometry, allocation."""

from murkit.propulsion.params import PropellerMap, StaticPwmMap, ThrusterParams

__all__ = ["PropellerMap", "StaticPwmMap", "ThrusterParams"]
