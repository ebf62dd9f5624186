"""The package's import graph, read from the ast of every module: each floor (a
subpackage) imports only the floors below it, no module imports a private name from
another, and there is no import cycle (lazy imports included)."""

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "scara_pin"


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path) -> list[tuple[str, list[str]]]:
    """(imported module, names) of every import statement in a module, lazy ones too."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [a.name for a in node.names]
            if not node.module:  # from . import x: x is a module
                out += [(f"{target}.{n}", []) for n in names]
            else:
                out.append((target, names))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
    return [(t, n) for t, n in out if t == "scara_pin" or t.startswith("scara_pin.")]


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def private(name: str) -> bool:
    """_x is private; dunders (__version__, __init__) are not."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_no_module_imports_a_private_name_from_another():
    bad = []
    for name, path in MODULES.items():
        for target, names in imports(path):
            if any(private(part) for part in target.split(".")):
                bad.append(f"{name} imports private module {target}")
            bad += [f"{name} imports {target}.{n}" for n in names
                    if private(n) and target != name]
    assert not bad, "\n".join(bad)


def _resolve(target: str) -> str | None:
    """The module a target names (a module, or a package whose name is imported)."""
    while target and target not in MODULES:
        target = target.rsplit(".", 1)[0] if "." in target else ""
    return target or None


def test_the_package_has_no_import_cycle():
    graph = {name: set() for name in MODULES}
    for name, path in MODULES.items():
        for target, names in imports(path):
            for t in [f"{target}.{n}" for n in names if f"{target}.{n}" in MODULES] or [target]:
                dep = _resolve(t)
                if dep and dep != name and not (name.startswith(dep + ".")
                                                or dep == "scara_pin"):
                    graph[name].add(dep)
    state: dict[str, int] = {}
    cycles = []

    def visit(node, stack):
        state[node] = 1
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                cycles.append(" -> ".join(stack[stack.index(dep):] + [dep]))
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "\n".join(cycles)


def test_one_ros2_step_and_one_rk4_step_in_the_package():
    text = {name: path.read_text() for name, path in MODULES.items()}
    ros2 = [n for n, t in text.items() if "def ros2_stage(" in t or "def ros2_step(" in t]
    rk4 = [n for n, t in text.items() if "def rk4_stage(" in t or "def rk4_step(" in t]
    assert ros2 == ["scara_pin.engine.kernels"] and rk4 == ["scara_pin.engine.kernels"]


#: The imports a function may make late, and why: each costs import time that most uses
#: of the package never need, or is an optional extra.
LAZY = {
    "matplotlib": "figures only: matplotlib is imported where a figure is drawn",
    "distributed": "the optional [dask] extra",
    "pandas": "optional: to_pandas only",
    "scara_pin.viz.scene": "the viewer stack (meshcat, tornado, zmq) costs 0.4 s to import",
    "scara_pin.viz.server": "as scara_pin.viz.scene",
    "scara_pin.commands": "the CLI owns its signals before the library loads (seconds, cold)",
    "scara_pin.parser": "the CLI owns its signals before its options are built",
    "scipy.integrate": "the variable-step reference only (integrator 'scipy'): with "
                       "scipy.optimize it costs 0.3 s at every start",
    "scipy.linalg": "expm for a hold's discrete loop only; scipy.linalg costs 0.2 s at "
                    "every start",
    "scipy.optimize": "a root or a minimum in a few scans and fits; 0.16 s at every start",
    "yourdfpy": "only for a yourdfpy.URDF (build_urdf): its trimesh, networkx and "
                "scipy.spatial cost 0.45 s at every start",
}


def _local_imports(path: Path):
    """(line, imported module) of every import made inside a function of a module."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text())
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.ImportFrom):
                base = package.split(".")[: len(package.split(".")) - max(node.level - 1, 0)]
                target = (".".join(base + ([node.module] if node.module else []))
                          if node.level else node.module)
                yield node.lineno, target
            elif isinstance(node, ast.Import):
                for a in node.names:
                    yield node.lineno, a.name


#: The modules whose functions may import any floor late, and why.
LAZY_IN = {
    "scara_pin.commands": "each command loads the floors it needs: simulate and dynamics "
                          "start without TOPP-RA (and the matplotlib it imports), the design "
                          "studies, the report or sweeps",
    "scara_pin.cli": "the signal handlers come first, every import of the package after "
                     "them (a signal inside an import waits for it to end)",
    "scara_pin": "__version__ reads importlib.metadata (50 ms) on first use, not while the "
                 "command has no signal handlers yet",
}


def test_imports_are_at_module_level_except_the_lazy_stacks():
    late = [f"{name}:{line} imports {target} inside a function"
            for name, path in MODULES.items() for line, target in _local_imports(path)
            if not any(target == k or target.startswith(k + ".") for k in LAZY)
            and name not in LAZY_IN]
    assert not late, "\n".join(late) + "\n(move them to the top, or name a reason in LAZY)"


@pytest.mark.parametrize("module, forbidden", [
    ("scara_pin.sim.result", "scara_pin.model.kinematics"),  # a result holds data; frames only
    # scans that need M are scara_pin.dynamics.workspace
    ("scara_pin.model.kinematics", "scara_pin.dynamics.terms"),
    ("scara_pin.engine.integrators", "scara_pin.sim.simulate"),  # the error carries the data
])
def test_dependency_direction(module, forbidden):
    targets = {_resolve(t) for t, _ in imports(MODULES[module])}
    assert forbidden not in targets


#: The floors, lowest first: a module imports only from its own floor and those below.
#: The public API (``scara_pin/__init__.py``) and the CLI sit on top of all of them.
FLOORS = ("core", "model", "dynamics", "motion", "control", "engine", "design", "sim",
          "metrics", "sweeps", "engineering", "study", "viz", "report")
TOP = ("scara_pin", "scara_pin.cli", "scara_pin.commands", "scara_pin.parser")


def floor_of(module: str) -> int:
    """The floor of a module: its index in FLOORS, or one above them all for the top."""
    if module in TOP:
        return len(FLOORS)
    return FLOORS.index(module.split(".")[1])


def test_every_module_lives_on_a_floor_and_the_top_holds_at_most_five():
    top_level = sorted(p.stem for p in PACKAGE.glob("*.py"))
    assert top_level == ["__init__", "cli", "commands", "parser"], top_level
    assert len(top_level) <= 5
    folders = sorted(p.name for p in PACKAGE.iterdir()
                     if p.is_dir() and (p / "__init__.py").exists())
    assert folders == sorted(FLOORS)
    for name in MODULES:
        floor_of(name)  # raises for a module outside the floors


def test_every_import_runs_down_the_floors():
    """For every import of every module (lazy ones too): the imported module's floor is
    at or below the importer's."""
    up = []
    for name, path in MODULES.items():
        for target, names in imports(path):
            for t in [f"{target}.{n}" for n in names if f"{target}.{n}" in MODULES] or [target]:
                dep = _resolve(t)
                if dep is None or dep == "scara_pin" and name in TOP:
                    continue
                if dep == "scara_pin" or floor_of(dep) > floor_of(name):
                    up.append(f"{name} ({FLOORS[floor_of(name)] if name not in TOP else 'top'})"
                              f" imports {dep}")
    assert not up, "\n".join(up)


def test_the_floor_check_sees_an_upward_import(tmp_path):
    """The check itself: a module of core that imported the report would be caught."""
    fake = tmp_path / "scara_pin" / "core" / "fake.py"
    fake.parent.mkdir(parents=True)
    fake.write_text("from ..report.build import write_report\n")
    (target, _), = [(t, n) for t, n in imports_of_text(fake, "scara_pin.core.fake")]
    assert floor_of(_resolve(target)) > floor_of("scara_pin.core.fake")


def imports_of_text(path: Path, me: str) -> list[tuple[str, list[str]]]:
    """As :func:`imports`, for a file outside the package (named ``me``)."""
    package = me.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package.split(".")
            base = base[: len(base) - (node.level - 1)]
            out.append((".".join(base + ([node.module] if node.module else [])),
                        [a.name for a in node.names]))
    return out


#: The report's sections that compare the two robots as built: every robot they load and
#: every run they make names its actuator set (``actuators=``), the ideal torque sources
#: included (``actuators=None``, said outright).
ONE_PLANT_SECTIONS = ("fair", "digital", "cycle", "conclusions")


def test_the_comparison_sections_run_one_plant():
    missing = []
    for path in [PACKAGE / "report" / "plant.py",
                 *(PACKAGE / "report" / "sections" / f"{key}.py" for key in ONE_PLANT_SECTIONS)]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) in (
                    "RunSpec", "load_robot", "cycle_time"):
                if not any(k.arg == "actuators" for k in node.keywords):
                    missing.append(f"{path.name}:{node.lineno} {node.func.id}(...) without "
                                   "actuators=")
                words = {k.arg for k in node.keywords}
                if "control_rate" in words and "control_delay" not in words:
                    missing.append(f"{path.name}:{node.lineno} {node.func.id}(...) sampled "
                                   "without control_delay= (the digital comparisons' delay)")
    assert not missing, "\n".join(missing)


def test_a_section_imports_no_other_section():
    """What sections share lives below them (the plant, the study's runs, the verdicts);
    what one computes for another is handed on as a typed record, never imported."""
    crossed = []
    for name, path in MODULES.items():
        if not name.startswith("scara_pin.report.sections."):
            continue
        for target, names in imports(path):
            for t in [f"{target}.{n}" for n in names if f"{target}.{n}" in MODULES] or [target]:
                dep = _resolve(t)
                if dep and dep.startswith("scara_pin.report.sections.") and dep != name:
                    crossed.append(f"{name} imports {dep}")
    assert not crossed, "\n".join(crossed)


def test_no_dispatch_on_a_class_name_or_a_plant_name():
    """Types are checked with isinstance, not by their names; a plant is told apart by its
    class, not by a name string."""
    bad = []
    for name, path in MODULES.items():
        for k, line in enumerate(path.read_text().splitlines(), start=1):
            code = line.split("#")[0]
            if re.search(r"__name__\s*(==|in)\s", code) and "__main__" not in code:
                bad.append(f"{name}:{k}: {line.strip()}")
            if re.search(r"""name["']?,?\s*["']?["']?\)?\s*==\s*["']pinocchio["']""", code):
                bad.append(f"{name}:{k}: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_the_controllers_docstring_names_every_registered_law():
    """The list of laws in scara_pin.control.controller's docstring is the registry's."""
    from scara_pin.control import REGISTRY, controller

    listed = [line.split()[0] for line in controller.__doc__.splitlines()
              if line.startswith("    ") and line.split() and line.split()[0] in REGISTRY]
    assert listed == list(REGISTRY)

