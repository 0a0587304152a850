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

:class:`RunawayWatch` makes both checks after every chunk at the cost of a few NumPy calls: each is first
screened by a bound that can only clear a state the exact test (:func:`state_runaway`, :func:`energy_runaway`)
would clear too, and the exact test runs only where the screen cannot tell (decision 025).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from murkit.sim.energy import EnergyAccount, EnergyBalance, StoredEnergyForm
from murkit.sim.numerical_faults import Fault
from murkit.sim.system import MorphologySystem

SOUND_SPEED = 1500.0
"""Speed of sound in sea water, m/s (about 1500 m/s at 10 °C and 35 psu): no hull speed beyond it is modelled."""

ENERGY_RELATIVE_LIMIT = 0.1
"""Largest energy-balance error accepted, as a fraction of the largest energy flow of the run."""

ENERGY_ABSOLUTE_FLOOR = 1.0
"""Energy-balance errors below this (J) are never a fault: at rest every flow is round-off."""

SCREEN_ROUND_OFF = 1e-9
"""Relative size (of the summed terms) allowed for the difference between a screen's arithmetic and the exact
test's: round-off is ~1e-16 of it, so a screen that clears by this margin clears the exact test too."""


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


class RunawayWatch:
    """Both runaway checks of a run after each chunk (module docstring), screened per chunk.

    Parameters
    ----------
    names : sequence of str
        Module names in state order.
    sizes : (n, 3) array
        Hull boxes (length, width, height), m.
    system : MorphologySystem
        The run's modules (their mass matrices, weights and buoyancies for the energy screen).
    """

    def __init__(self, names: Sequence[str], sizes: np.ndarray, system: MorphologySystem) -> None:
        self.names = tuple(names)
        self.sizes = np.asarray(sizes, dtype=float)
        r2 = 0.25 * float((self.sizes * self.sizes).sum(axis=1).max()) if self.sizes.size else 0.0
        # every |v_k| <= this keeps |v|^2 <= 3 max|v_k|^2 and (|w| r)^2 <= 3 max|w_k|^2 r^2 below c^2
        self._quick_speed = SOUND_SPEED / np.sqrt(3.0 * max(1.0, r2)) * (1.0 - SCREEN_ROUND_OFF)
        self._form = StoredEnergyForm(system) if StoredEnergyForm.applies(system) else None

    def check(
        self,
        system: MorphologySystem,
        X: np.ndarray,
        energy: EnergyAccount | None,
        *,
        t: float,
        step: int,
        dt: float,
    ) -> Fault | None:
        """The runaway fault of the state after ``step`` steps, else None.

        The same fault as :func:`state_runaway` and :func:`energy_runaway` on the account's balance give.

        Parameters
        ----------
        system : MorphologySystem
            The current system (the exact energy balance is measured on it).
        X : (n, 13) array
            States ``[p, q, v_b, w_b]`` after ``step`` steps.
        energy : EnergyAccount or None
            The run's energy account; None where the balance is not checked (energy off, or a current).
        t : float
            Time of ``X``, s.
        step : int
            Steps done.
        dt : float
            Step, s.
        """
        fault = None
        if not float(np.abs(X[:, 7:13]).max()) <= self._quick_speed:  # NaN: not <=, the exact test decides
            fault = state_runaway(self.names, X, self.sizes, t=t, step=step, dt=dt)
        if fault is None and energy is not None and self._energy_may_fail(energy, X):
            fault = energy_runaway(energy.balance(system, X, t), step=step, dt=dt)
        return fault

    def _energy_may_fail(self, energy: EnergyAccount, X: np.ndarray) -> bool:
        """False only where :func:`energy_runaway` of this state's balance is sure to be None.

        The screen measures the stored energy with :class:`~murkit.sim.energy.StoredEnergyForm` and the
        scale with the lower bound ``max(|sum W_thr + sum W_ext|, D, |change|, |Delta_proj|)``, both within
        :data:`SCREEN_ROUND_OFF` of their terms' size of the exact balance's values.
        """
        form = self._form
        if form is None:
            return True
        stored = form.total(X)
        work = energy.work
        thr, ext, dis = work.sum(axis=0).tolist()
        proj = float(energy.projections)
        initial = float(energy.initial)
        change = stored - initial
        error = change - (thr + ext - dis + proj)
        flows = float(np.abs(work).sum()) + abs(proj) + abs(initial)
        margin = SCREEN_ROUND_OFF * (form.magnitude(X, stored) + flows + 1.0)
        if abs(error) + margin <= ENERGY_ABSOLUTE_FLOOR:
            return False
        scale = max(abs(thr + ext), dis, abs(change), abs(proj)) - margin
        return not abs(error) + margin <= ENERGY_RELATIVE_LIMIT * scale
