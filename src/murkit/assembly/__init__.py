"""Controlling any morphology: assembly allocation, a controller from the generated model, thruster faults.

* :mod:`~murkit.assembly.frame`: the assembly frame at the combined CoM and the twist map ``G``;
* :mod:`~murkit.assembly.allocation`: the assembly configuration matrix, actuation report, pseudo-inverse and
  QP allocation;
* :mod:`~murkit.assembly.linearise`: the composite model from the simulator's physics (CasADi), hover
  linearisation;
* :mod:`~murkit.assembly.lqr` and :mod:`~murkit.assembly.mpc`: LQR with integral action, and the MPC option;
* :mod:`~murkit.assembly.design`: one assembly's frame, layout, hover model and gain from the current poses;
* :mod:`~murkit.assembly.config`: what the controller is told (its configuration, the scheduled thruster
  faults), importable without the controller's solvers;
* :mod:`~murkit.assembly.controller`: the controller that rebuilds itself when the morphology changes;
* :mod:`~murkit.assembly.thruster_faults`: fault injection and residual-based detection;
* :mod:`~murkit.scenario.control_sections`: the ``controller:`` and ``faults:`` scenario sections.
"""
