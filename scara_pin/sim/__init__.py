"""Simulation: the description of a run, the engine, the integrators and the result.

- :mod:`.spec`: :class:`~.spec.RunSpec` (one frozen description of a run) and
  :class:`~.spec.RunInfo` (what a run did);
- :mod:`.kernels` and :mod:`.engine`: the one fixed-step engine (ROS2 and RK4);
- :mod:`.loop`: the closed loop's right-hand side and Jacobian in numpy, and the
  reference table (for the scipy reference and the RK4 stability check);
- :mod:`.integrators`: RK4's stability region and the variable-step scipy reference;
- :mod:`.result`: the frozen :class:`~.result.SimulationResult`;
- :mod:`.simulate`: :func:`~.simulate.simulate`.

This package's ``__init__`` exports nothing, so ``scara_pin.sim.simulate`` is the
module and ``scara_pin.simulate`` the function.
"""
