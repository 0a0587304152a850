"""Force bookkeeping of the towing rig (spec 03, identification steps 3 and 5; table P6).

- Measured total (drag positive, i.e. opposing the motion): ``f_D = f_m1 + f_m2 - f_m3 cos(phi)`` from two
  load cells and a strain gauge on a wire at angle ``phi``.
- The mounting bracket's own drag ``f_B(u) = 25.06 |u| u + 4 u`` N (table P6) is subtracted:
  hull drag ``f_hull = f_D - f_B(u)``.
- With thrusters engaged, the rig holds the difference between drag and thrust, so the thrust along the tow
  axis is ``tau = f_B(u) + f_hull(u) - f_D`` ("thrust = measured force + bracket drag + hull drag" with the
  measured force counted positive along the thrust).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from murkit.errors import ParameterError


@dataclass(frozen=True, kw_only=True, slots=True)
class BracketDrag:
    """Drag of the towing bracket ``f_B(u) = quadratic |u| u + linear u`` (table P6 defaults).

    Attributes
    ----------
    quadratic : float
        kg/m (N s^2/m^2).
    linear : float
        kg/s (N s/m).
    """

    quadratic: float = 25.06
    linear: float = 4.0

    def __post_init__(self) -> None:
        for key in ("quadratic", "linear"):
            value = getattr(self, key)
            if not np.isfinite(value) or value < 0.0:
                raise ParameterError(
                    f"bracket drag '{key}' must be a finite number >= 0, got {value}", key=key
                )

    def force(self, speed: np.ndarray | float) -> np.ndarray:
        """Bracket drag ``f_B(u)``, N, at speed ``u`` (m/s; any shape)."""
        u = np.asarray(speed, dtype=float)
        return np.asarray(self.quadratic * np.abs(u) * u + self.linear * u)


NO_BRACKET = BracketDrag(quadratic=0.0, linear=0.0)
"""No bracket correction (rotating rigs, or data already corrected)."""


def total_force(f_m1: np.ndarray, f_m2: np.ndarray, f_m3: np.ndarray, phi: np.ndarray | float) -> np.ndarray:
    """Total measured force ``f_D = f_m1 + f_m2 - f_m3 cos(phi)`` (module docstring).

    Parameters
    ----------
    f_m1, f_m2 : (n,) arrays
        Load-cell forces, N.
    f_m3 : (n,) array
        Strain-gauge (wire) force, N.
    phi : float or (n,) array
        Wire angle, rad.

    Returns
    -------
    (n,) array, N
    """
    return np.asarray(
        np.asarray(f_m1, dtype=float)
        + np.asarray(f_m2, dtype=float)
        - np.asarray(f_m3, dtype=float) * np.cos(phi)
    )


def hull_drag(f_total: np.ndarray | float, speed: np.ndarray | float, bracket: BracketDrag) -> np.ndarray:
    """Hull drag ``f_D - f_B(u)``, N, from the total and the speed (m/s); shapes broadcast."""
    return np.asarray(np.asarray(f_total, dtype=float) - bracket.force(speed))


def thrust_from_tow(
    f_total: np.ndarray | float,
    speed: np.ndarray | float,
    hull_drag_force: np.ndarray | float,
    bracket: BracketDrag,
) -> np.ndarray:
    """Thrust along the tow axis ``tau = f_B(u) + f_hull(u) - f_D``, N (module docstring).

    Parameters
    ----------
    f_total : float or array
        Measured total ``f_D`` (drag positive), N.
    speed : float or array
        Tow speed, m/s.
    hull_drag_force : float or array
        Hull drag at that speed, N (e.g. from a drag fit).
    bracket : BracketDrag

    Returns
    -------
    array, N (broadcast shape)
    """
    return np.asarray(bracket.force(speed) + np.asarray(hull_drag_force, dtype=float) - np.asarray(f_total))
