"""Sweep scenarios: the TOML schema (derived from :class:`~scara_pin.sim.spec.RunSpec`),
grids, seeded Monte Carlo draws, and the validation that names the field.

A scenario file::

    name = "payload"
    [base]                        # every run starts from these values
    robot = "rprr"
    trajectory = "linear-1"
    conventions = "published"
    [grid]                        # full factorial over these lists
    controller = ["pd", "pd-smc", "apd-smc"]
    payload = [0.0, 1.0, 2.0]
    [monte_carlo]                 # optional: n seeded draws for every grid point
    n = 20
    seed = 1
    uniform = { friction_scale = [0.5, 2.0] }
    normal = { "mass_scale.forearm" = [1.0, 0.1] }   # mean, SD
    choice = { trajectory = ["linear-1", "circle-2"] }

Parameters: see :data:`PARAMETERS`. ``scale`` parameters use dotted names
(``mass_scale.tool``, ``inertia_scale.arm``, ``gain_scale.kd``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import re
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import ScaraPinError
from ..core.io import read_input
from ..core.validation import MAX_RUNS, suggestion
from ..sim.spec import SCALE_GROUPS, SWEEP_PARAMETERS


class ScenarioError(ScaraPinError):
    """A malformed scenario: the message names the file, the section and the field."""


#: Parameter name -> check(value) (raises ScaraPinError naming the field); derived from
#: the fields of :class:`~scara_pin.sim.spec.RunSpec`, with dotted scale keys.
def _robot(value):
    """A scenario's robot, checked as the spec does, and a URDF path also for existence
    (here, when the scenario is read: a spec, a value, does no I/O)."""
    value = SWEEP_PARAMETERS["robot"](value)
    if isinstance(value, str) and value.lower().endswith(".urdf") and not Path(value).is_file():
        raise ScaraPinError(f"no URDF file {value!r}; give the path of an existing .urdf file")
    return value


PARAMETERS = {**SWEEP_PARAMETERS, "robot": _robot}
REQUIRED = ("robot", "trajectory", "controller")
#: Most runs a scenario may hold, unless ``max_runs`` (CLI ``--max-runs``) says more.
#: Largest scenario file read [bytes].
MAX_SCENARIO_BYTES = 2**20


@dataclass(frozen=True)
class MonteCarlo:
    n: int
    seed: int
    uniform: dict = field(default_factory=dict)
    normal: dict = field(default_factory=dict)
    choice: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    name: str
    base: dict
    grid: dict
    monte_carlo: MonteCarlo | None
    source: str = ""

    def count(self) -> int:
        """The number of runs (grid points x draws), without building them."""
        points = math.prod(len(v) for v in self.grid.values())
        return points * (self.monte_carlo.n if self.monte_carlo is not None else 1)

    def iter_runs(self) -> Iterator[dict]:
        """Every run's parameters, one at a time, in a fixed order (grid points x
        draws); the draws of one grid point repeat for every point (one seed)."""
        keys = list(self.grid)
        mc = self.monte_carlo
        for combo in itertools.product(*(self.grid[k] for k in keys)):
            point = dict(zip(keys, combo, strict=True))
            rng = np.random.default_rng(mc.seed) if mc is not None else None
            for _ in range(mc.n if mc is not None else 1):
                draw = {}
                if mc is not None:
                    for k, (lo, hi) in mc.uniform.items():
                        draw[k] = float(rng.uniform(lo, hi))
                    for k, (mu, sd) in mc.normal.items():
                        draw[k] = float(rng.normal(mu, sd))
                    for k, options in mc.choice.items():
                        draw[k] = options[int(rng.integers(len(options)))]
                run = {**self.base, **point, **draw}
                for k, v in run.items():
                    try:
                        run[k] = PARAMETERS[k](v)
                    except ValueError as exc:  # ScaraPinError is a ValueError
                        raise ScenarioError(f"{self.source}: parameter '{k}' drawn or set to "
                                            f"{v!r}: {exc}") from None
                yield run

    def runs(self) -> list[dict]:
        """Every run's parameters, in a fixed order (:meth:`iter_runs`)."""
        return list(self.iter_runs())

    def fingerprint(self) -> str:
        """A hash of what the scenario asks for (base, grid, draws), not of its name."""
        mc = self.monte_carlo
        definition = {"base": self.base, "grid": self.grid,
                      "monte_carlo": None if mc is None else dataclasses.asdict(mc)}
        return hashlib.sha1(json.dumps(definition, sort_keys=True).encode()).hexdigest()[:16]


def _check_params(table: dict, where: str, *, lists: bool) -> dict:
    out = {}
    for key, value in _flatten(table).items():
        if key not in PARAMETERS:
            raise ScenarioError(f"{where}: unknown parameter '{key}'"
                                f"{suggestion(key, PARAMETERS)} (known: "
                                f"{', '.join(sorted(PARAMETERS))})")
        values = value if lists else [value]
        if lists and (not isinstance(value, list) or not value):
            raise ScenarioError(f"{where}: parameter '{key}' must be a non-empty list")
        seen = []
        for v in values:
            try:
                checked = PARAMETERS[key](v)
            except ValueError as exc:
                raise ScenarioError(f"{where}: parameter '{key}': {exc}") from None
            if lists and checked in seen:
                raise ScenarioError(f"{where}: parameter '{key}' lists {v!r} twice; give "
                                    "each value once")
            seen.append(checked)
        out[key] = value
    return out


def _flatten(table: dict, prefix: str = "") -> dict:
    """{'mass_scale': {'tool': [..]}} -> {'mass_scale.tool': [..]}."""
    out = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and name in SCALE_GROUPS:
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


_PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


def load_scenario(path: str | Path, *, max_runs: int = MAX_RUNS) -> Scenario:
    """Read and validate a scenario file (a regular file of at most 1 MiB); errors
    name the field. A scenario of more than ``max_runs`` runs is refused.

    path : the TOML file; max_runs : the most runs it may expand to
    """
    path = Path(path)
    try:
        raw = read_input(path, what="scenario", max_bytes=MAX_SCENARIO_BYTES)
    except ScenarioError:
        raise
    except ScaraPinError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") \
            from None
    except RecursionError:
        raise ScenarioError(f"{path}: nested too deeply to be a scenario") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return parse_scenario(data, source=str(path), max_runs=max_runs)


def parse_scenario(data: dict, *, source: str = "scenario",
                   max_runs: int = MAX_RUNS) -> Scenario:
    """A scenario from its parsed TOML (see the module docstring); refused, naming the
    field, when malformed or when it holds more than ``max_runs`` runs.

    data : the parsed TOML (a dict); source : its name in messages; max_runs : the most
    runs it may expand to
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario is a table, got {type(data).__name__}")
    known = {"name", "base", "grid", "monte_carlo"}
    for key in data:
        if key not in known:
            raise ScenarioError(f"{source}: unknown section or key '{key}'"
                                f"{suggestion(key, known)} (expected "
                                f"{', '.join(sorted(known))})")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not _PLAIN_NAME.fullmatch(name) or name in (".", ".."):
        raise ScenarioError(f"{source}: 'name' must be a plain name (letters, digits, '.', "
                            f"'_', '-'; no '/' or '..'), got {name!r}: it names the default "
                            "output folder sweeps/<name>")
    base = _check_params(data.get("base", {}), f"{source} [base]", lists=False)
    grid = _check_params(data.get("grid", {}), f"{source} [grid]", lists=True)
    mc = None
    if "monte_carlo" in data:
        m = data["monte_carlo"]
        where = f"{source} [monte_carlo]"
        for key in m:
            if key not in ("n", "seed", "uniform", "normal", "choice"):
                raise ScenarioError(f"{where}: unknown key '{key}' (expected n, seed, uniform, "
                                    "normal, choice)")
        n, seed = m.get("n"), m.get("seed", 0)
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise ScenarioError(f"{where}: 'n' must be an integer >= 1, got {n!r}")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ScenarioError(f"{where}: 'seed' must be an integer >= 0, got {seed!r}")
        dists = {}
        for kind in ("uniform", "normal", "choice"):
            if kind == "choice":  # lists of values, like a grid
                dists[kind] = _check_params(m.get(kind, {}), f"{where}.choice", lists=True)
                continue
            table = _flatten(m.get(kind, {}))
            for key, v in table.items():
                if key not in PARAMETERS:
                    raise ScenarioError(f"{where}.{kind}: unknown parameter '{key}'")
                what = "[low, high]" if kind == "uniform" else "[mean, sd]"
                if not (isinstance(v, list) and len(v) == 2
                        and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                and math.isfinite(x) for x in v)):
                    raise ScenarioError(f"{where}.{kind}: '{key}' must be {what} of finite "
                                        f"numbers, got {v!r}")
                if kind == "uniform" and v[0] > v[1]:
                    raise ScenarioError(f"{where}.uniform: '{key}' needs low <= high, "
                                        f"got {v!r}")
                if kind == "normal" and v[1] < 0:
                    raise ScenarioError(f"{where}.normal: '{key}' needs an SD >= 0, "
                                        f"got {v[1]!r}")
            dists[kind] = table
        mc = MonteCarlo(n, seed, **dists)
    if not grid and mc is None and not base:
        raise ScenarioError(f"{source}: needs a [grid], a [monte_carlo] or at least a [base]")
    scenario = Scenario(name, base, grid, mc, source)
    given = set(base) | set(grid) | (set() if mc is None else
                                     {*mc.uniform, *mc.normal, *mc.choice})
    missing = [k for k in REQUIRED if k not in given]
    if missing:
        raise ScenarioError(f"{source}: every run needs {', '.join(REQUIRED)}; "
                            f"'{missing[0]}' is set in neither [base] nor [grid]")
    count = scenario.count()
    if count > max_runs:
        raise ScenarioError(f"{source}: holds {count:.4g} runs, more than the limit of "
                            f"{max_runs:,}; shrink the grid or monte_carlo.n, or raise the "
                            "limit (CLI --max-runs, load_scenario(max_runs=...))")
    for _ in scenario.iter_runs():  # every drawn value checked now, one run at a time
        pass
    return scenario


def run_id(params: dict) -> str:
    """A stable identifier of one run's parameters."""
    return hashlib.sha1(json.dumps(params, sort_keys=True).encode()).hexdigest()[:12]
