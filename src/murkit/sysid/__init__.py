"""System identification from tank experiments (spec 03, "Identification from tank experiments").

The chain, one module per step:

- :mod:`murkit.sysid.data`: CSV readers (documented columns and units) that raise
  :class:`murkit.errors.DataError` naming the file and the column.
- :mod:`murkit.sysid.steady`: Butterworth low-pass, moving mean, despiking and steady-segment detection; a
  plateau is reduced to a mean and a variance (step 1).
- :mod:`murkit.sysid.fusion`: weighted-least-squares fusion of repeated runs (step 2).
- :mod:`murkit.sysid.bookkeeping`: load cells + strain gauge, bracket drag, thrust from a tow (step 3).
- :mod:`murkit.sysid.lsq`: bounded (weighted) least squares with Student-t intervals, delta-method bands and
  the outlier rule shared by every fit.
- :mod:`murkit.sysid.drag_fit`: ``f_D(u) = c1 |u| u + c2 u`` (step 4).
- :mod:`murkit.sysid.thruster_fit`: PWM -> RPM, ``K_T(J)``, thrust-loss map, the two static maps (step 5).
- :mod:`murkit.sysid.free_decay`: simulation-based least squares of a free-decay roll record (step 6).
- :mod:`murkit.sysid.decay_rig`: the free-decay rig (two hulls on a rod), its pendulum equation and the
  fit's starting point; :mod:`murkit.sysid.decay_simulation`: the rig on murkit's morphology simulator and
  the fit.
- :mod:`murkit.sysid.extrapolate`: ratio rules for unmeasured axes (spec 01).
- :mod:`murkit.sysid.pipeline`: the steps chained for the ``murkit identify`` command (the drag chain in
  :mod:`murkit.sysid.drag_pipeline`, the thruster chain in :mod:`murkit.sysid.thruster_pipeline`, their
  steady-segment settings and records in :mod:`murkit.sysid.segments`).
- :mod:`murkit.sysid.preset_writer`: identified coefficients as a preset file.
- :mod:`murkit.sysid.synthetic`: seeded synthetic data sets (``python -m murkit.sysid.synthetic``).
- :mod:`murkit.sysid.profiles`: the time profiles of those data sets (raised-cosine ramps, PWM staircases).
"""
