"""Plausibility bounds shared by every file murkit reads (scenario, docking scenario, preset files) and the core.

A number beyond these is a typo or an attack, not a vehicle: refusing it at its key keeps overflow, endless runs
and absurd allocations out of the solvers. The bounds are generous (orders of magnitude beyond any MUR) and stated
in SI units. The reasoning is in ``docs/decisions/`` (hardening) and the scenario reference.
"""

from __future__ import annotations

MAX_POSITION_M = 1e6
"""Largest |coordinate| of a position or connection point, m (1000 km: anything beyond is a typo)."""
MAX_SPEED = 1e3
"""Largest |entry| of an initial velocity (m/s, rad/s) or of the current (m/s)."""
MAX_WRENCH = 1e9
"""Largest |entry| of a constant input wrench, N and N m."""
MAX_ANGLE_DEG = 1e4
"""Largest |initial Euler angle|, degrees (about 28 turns)."""
MAX_GRAVITY = 1e3
"""Largest gravitational acceleration, m/s^2 (100 g)."""
MAX_DENSITY = 1e5
"""Largest fluid density, kg/m^3 (five times osmium)."""
MAX_DURATION_S = 1e7
"""Longest run and latest time of any event or table row, s (about 116 days)."""
MAX_STEPS = 100_000_000
"""Most integration steps (duration / dt) of one run."""
MAX_GAIN = 1e6
"""Largest Baumgarte gain, 1/s."""
MAX_PARAMETER = 1e9
"""Largest |value| of a module parameter in SI (mass kg, inertia kg m^2, coefficients, volume, lengths m):
with it, the weight, buoyancy and every force and moment the dynamics form stay far from overflow."""
MAX_COUNT = 1_000_000
"""Most entries of a count-valued setting not covered elsewhere (samples of a docking run, SQP/IPOPT iterations)."""
MAX_HORIZON = 10_000
"""Longest MPC horizon and most negotiation rounds per sample (the problem grows linearly with both)."""
MAX_SAMPLE_TIME_S = 3600.0
"""Longest controller sample time or time budget, s."""
