"""Simulation: the description of a run, planning and running it, and the result (the
engine, its kernels and integrators are :mod:`scara_pin.engine`, the floor below).

- :mod:`.options`: the run's options declared once (RunSpec's fields, simulate's
  keywords, the simulate command's flags);
- :mod:`.spec`: :class:`~.spec.RunSpec` (one frozen description of a run) and
  :class:`~.spec.RunInfo` (what a run did);
- :mod:`.simulate`: :func:`~.simulate.plan_run` and :func:`~.simulate.simulate`;
- :mod:`.batch`: many runs on a process pool (:func:`~.batch.run_many`);
- :mod:`.result`: the frozen :class:`~.result.SimulationResult`;
- :mod:`.figures`: a run's and a sweep's matplotlib figures.

This package's ``__init__`` exports nothing, so ``scara_pin.sim.simulate`` is the
module and ``scara_pin.simulate`` the function.
"""
