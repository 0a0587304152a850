"""A run that has left physics stops as failed, not completed (issue 15, item 5, run-time half).

The load-time check (:mod:`murkit.sim.stability`) refuses a fixed RK4 step beyond a free module's stability at
rest. It cannot see everything: modes that appear at speed, controllers, welded assemblies. After each chunk of
steps (at most :data:`~murkit.sim.options.MAX_CHUNK`) the run is checked for two signs that its numbers no
longer describe a vehicle in water:

- **runaway state**: a module faster than the speed of sound in sea water (:data:`SOUND_SPEED`, 1500 m/s), or
  spinning so fast that a point of its hull would be (``|w| > c / r``, ``r`` half its hull box's diagonal). No
  model murkit has (incompressible added mass and damping) means anything there;
- **energy created from nothing**: without a current the balance ``E(t) - E(0) = W_thr + W_ext - D +
  Delta_proj`` (:mod:`murkit.sim.energy`) closes to the integration error (1e-12 relative on the shipped
  examples). An error above :data:`ENERGY_RELATIVE_LIMIT` of the largest energy flow and above
  :data:`ENERGY_ABSOLUTE_FLOOR` is a step too long for the forces applied. With a current the balance does not
  close by construction and this test is not made.

Either stops the run with a :class:`~murkit.sim.numerical_faults.Fault` of kind ``"runaway"``: status
"failed", exit status 1, the diagnostic naming the time, the module and the measure.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from murkit.sim.energy import EnergyBalance
from murkit.sim.numerical_faults import Fault

SOUND_SPEED = 1500.0
"""Speed of sound in sea water, m/s (about 1500 m/s at 10 °C and 35 psu): no hull speed beyond it is modelled."""

ENERGY_RELATIVE_LIMIT = 0.1
"""Largest energy-balance error accepted, as a fraction of the largest energy flow of the run."""

ENERGY_ABSOLUTE_FLOOR = 1.0
"""Energy-balance errors below this (J) are never a fault: at rest every flow is round-off."""


def state_runaway(
    names: Sequence[str], X: np.ndarray, sizes: np.ndarray, *, t: float, step: int, dt: float
) -> Fault | None:
    """A fault when a module moves faster than any model holds (module docstring), else None.

    Parameters
    ----------
    names : module names in state order
    X : (n, 13) states ``[p, q, v_b, w_b]`` after ``step`` steps
    sizes : (n, 3) hull boxes (length, width, height), m
    t : time of ``X``, s
    step : steps done
    dt : step, s
    """
    v = X[:, 7:13]
    sq = v * v
    # squared speed and squared hull-tip speed (|w| r)^2, r^2 = |size|^2 / 4: the common case in a few ufuncs
    quick = np.maximum(sq[:, :3].sum(axis=1), sq[:, 3:].sum(axis=1) * (0.25 * (sizes * sizes).sum(axis=1)))
    if not (quick > SOUND_SPEED * SOUND_SPEED).any():  # NaN compares False, as below
        return None
    speed = np.linalg.norm(X[:, 7:10], axis=1)
    radius = 0.5 * np.linalg.norm(sizes, axis=1)
    tip = np.linalg.norm(X[:, 10:13], axis=1) * radius
    worst = np.maximum(speed, tip)
    i = int(np.argmax(worst))
    if not worst[i] > SOUND_SPEED:
        return None
    what = (
        f"its speed is {speed[i]:.3g} m/s"
        if speed[i] >= tip[i]
        else f"its angular rate is {np.linalg.norm(X[i, 10:13]):.3g} rad/s (hull tip {tip[i]:.3g} m/s)"
    )
    msg = (
        f"runaway at t = {t:.6g} s (step {step}): module '{names[i]}' has left physics: {what}, beyond the "
        f"speed of sound in water ({SOUND_SPEED:g} m/s) where no hydrodynamic model holds. An input is absurd "
        f"or the step dt = {dt:g} s is too long for the forces applied. The rows up to t = {t:.6g} s are kept "
        "but do not describe a vehicle."
    )
    return Fault(
        kind="runaway",
        t=t,
        step=step,
        t_good=t,
        module=names[i],
        terms=("speed",) if speed[i] >= tip[i] else ("angular rate",),
        message=msg,
        value=float(worst[i]),
        bound=SOUND_SPEED,
    )


def energy_runaway(balance: EnergyBalance, *, step: int, dt: float) -> Fault | None:
    """A fault when the energy balance no longer closes (module docstring), else None.

    Parameters
    ----------
    balance : the balance after ``step`` steps (no current: the caller does not ask otherwise)
    step : steps done
    dt : step, s
    """
    error = balance.error
    if not (abs(error) > ENERGY_ABSOLUTE_FLOOR and balance.relative_error > ENERGY_RELATIVE_LIMIT):
        return None
    t = balance.t
    msg = (
        f"runaway at t = {t:.6g} s (step {step}): the energy balance no longer closes: the stored energy "
        f"changed by {balance.change:.4g} J while the thrusters, the external wrenches, the damping and the "
        f"projections account for {balance.supplied:.4g} J (error {error:.3g} J, "
        f"{100 * balance.relative_error:.3g} % of the largest flow; a sound run stays far below "
        f"{100 * ENERGY_RELATIVE_LIMIT:g} %). The integration creates energy: the step dt = {dt:g} s is too long "
        f"for the forces applied. The rows up to t = {t:.6g} s are kept but are not a solution."
    )
    j = int(np.argmax(np.abs(balance.thruster_work) + np.abs(balance.external_work) + balance.dissipated))
    return Fault(
        kind="runaway",
        t=t,
        step=step,
        t_good=t,
        module=balance.module_names[j],
        terms=("energy balance",),
        message=msg,
        value=float(error),
        details={"energy_relative_error": float(balance.relative_error)},
    )
