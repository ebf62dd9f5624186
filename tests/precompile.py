"""Fill numba's on-disk caches before the suite's workers start (a cold cache: a fresh
clone), in two processes at once: ``python tests/precompile.py PART`` (0 or 1).

Each part compiles half of the package's warm-up
(:func:`scara_pin.sweeps.warmup.compile_part`), then half of what only the tests use: the
compiled chain functions (part 0) and the generated dynamics of the tests' other robots
(part 1), so that no two workers compile the same function at once."""

import sys
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def chain_functions() -> None:
    """Every compiled function of scara_pin.dynamics.chain, once (one signature serves
    every model)."""
    import numpy as np

    from scara_pin.dynamics import chain
    from scara_pin.model.robot import load_robot

    model = load_robot("rprr").model
    encoded = chain.encode(model)
    n = model.nv
    W = chain.workspace(n)
    q = v = a = np.zeros(n)
    out, M = np.zeros(n), np.zeros((n, n))
    A, B, Mi = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    chain.rnea(encoded, W, q, v, a, out)
    chain.crba(encoded, W, q, M)
    chain.aba(encoded, W, q, v, a, out)
    chain.aba_derivatives(encoded, W, q, v, a, A, B, Mi, out)
    chain.rnea_derivatives(encoded, W, q, v, a, out, A, B, M)


def generated_dynamics() -> None:
    """The generated dynamics of the tests' robots beyond the two SCARAs."""
    from test_chain import MODELS

    from scara_pin.dynamics.codegen import compiled_dynamics
    from scara_pin.model.robot import load_robot

    for model in (*MODELS.values(), load_robot("double_pendulum").model):
        compiled_dynamics(model)


if __name__ == "__main__":
    from scara_pin.sweeps.warmup import compile_part

    part = int(sys.argv[1])
    compile_part(part)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # compiled_dynamics returns None for a model it refuses; an error is a fault the
        # tests name too
        (chain_functions if part == 0 else generated_dynamics)()
