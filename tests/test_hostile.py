"""Hostile input (issue 18): each case ends in one clear line and exit 2, or a typed
error from the library, and loses nothing. Driven through the real CLI where a user
meets it."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.cli import main
from scara_pin.core.errors import ScaraPinTypeError
from scara_pin.core.io import MARKER, OutputError, write_folder
from scara_pin.sweeps.scenario import ScenarioError, parse_scenario
from scara_pin.sweeps.sweep import read_records, run_sweep, sweep_task

Q = ["0.1", "0.05", "0.7", "0.2"]
URDF_HEAD = '<?xml version="1.0"?>\n<robot name="r">\n'
LINK = ('<link name="{n}"><inertial><mass value="{m}"/><inertia ixx="0.01" iyy="0.01" '
        'izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>\n')


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(capsys, argv, *needles):
    code, out, err = _run(capsys, argv)
    assert code == 2, (out, err)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def _urdf(tmp_path, body: str, name: str = "r.urdf") -> Path:
    path = tmp_path / name
    path.write_text(URDF_HEAD + body + "</robot>\n")
    return path


def _joint(name, parent, child, kind="revolute", extra=""):
    limit = '<limit lower="-1" upper="1" effort="10" velocity="1"/>' if kind != "fixed" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><axis xyz="0 0 1"/>{limit}{extra}</joint>\n')


def _chain(*masses) -> str:
    links = "".join(LINK.format(n=f"l{i}", m=m) for i, m in enumerate(masses))
    joints = "".join(_joint(f"j{i}", f"l{i - 1}", f"l{i}") for i in range(1, len(masses)))
    return links + joints


# ------------------------------------------------------------------ JSON never holds NaN
@pytest.mark.parametrize("argv, needle", [
    (["dynamics", "--robot", "rprr", "--q", *Q, "--payload", "1e308", "--json"],
     "payload [kg] must be at most 1000"),
    (["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller", "pd",
      "--dt", "1e308", "--json"], "shorter than one step"),
    (["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller", "pd",
      "--t-end", "1e-13", "--json"], "shorter than one step"),
    (["simulate", "--robot", "rprr", "--trajectory", "joint", "--q-start", "0", "0", "0", "0",
      "--q-end", "1", "0.1", "1", "1", "--duration", "1e-300", "--controller", "pd", "--json"],
     "give a longer duration"),
])
def test_overflowing_inputs_are_refused_up_front(capsys, argv, needle):
    _one_line_error(capsys, argv, needle)


def test_a_huge_mass_urdf_is_refused_naming_the_link(tmp_path, capsys):
    path = _urdf(tmp_path, _chain(1.0, 1e300))
    _one_line_error(capsys, ["dynamics", "--robot", str(path), "--q", "0.1", "--json"],
                    "link 'l1' has mass 1e+300 kg")


def test_json_output_refuses_a_non_finite_number_by_key(capsys):
    from scara_pin.commands import _print_json

    with pytest.raises(sp.ScaraPinError, match=r"'M'\[1\] = inf"):
        _print_json({"M": [1.0, float("inf")]})


def test_a_run_with_non_finite_metrics_is_a_failed_record(monkeypatch):
    import scara_pin.sweeps.sweep as sw

    monkeypatch.setattr(sw, "flat_metrics", lambda r: ({"e_base_rms": float("nan")}, {}))
    monkeypatch.setattr(sw, "run_recorded", lambda spec: object())
    rec = sweep_task({"robot": "rprr", "trajectory": "linear-1", "controller": "pd"})
    assert rec["status"] == "failed" and "non-finite metric e_base_rms" in rec["error"]
    json.dumps(rec, allow_nan=False)  # a sweep can always write it


def test_writing_json_to_a_full_device_is_one_line():
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "scara_pin.cli", "dynamics", "--robot",
                               "rprr", "--q", *Q, "--json"], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().endswith("cannot write the output: No space left on device")
    assert done.stderr.count("\n") == 1, done.stderr


# ------------------------------------------------------------------ damaged sweep records
def test_records_of_the_wrong_shape_are_skipped_and_run_again(tmp_path):
    scenario = parse_scenario({"name": "d", "base": {"robot": "rprr", "trajectory": "linear-1",
                                                     "t_end": 0.05},
                               "grid": {"controller": ["pd", "pd-smc"]}})
    out = tmp_path / "sw"
    run_sweep(scenario, out, workers=1, figures=False)
    jsonl = out / "runs.jsonl"
    lines = jsonl.read_text().splitlines()
    first = json.loads(lines[0])
    hollow = {**first, "metrics": {}}  # "ok" with no metrics: not done
    jsonl.write_text(json.dumps(hollow) + "\n" + lines[1] + "\n" + '{"id":"zzz"}\n')
    with pytest.warns(UserWarning, match=r"skipped 2 damaged line\(s\) \(line 1, 3\)"):
        done = read_records(jsonl)
    assert list(done) == [json.loads(lines[1])["id"]]
    with pytest.warns(UserWarning):
        jsonl.write_text(json.dumps(hollow) + "\n" + lines[1] + "\n" + '{"id":"zzz"}\n')
        res = run_sweep(scenario, out, workers=1, figures=False)
    assert [r["status"] for r in res.records()] == ["ok", "ok"]


# ------------------------------------------------------------------ OS errors, leftovers
def test_an_unreadable_folder_above_the_output_is_one_line(tmp_path, monkeypatch, capsys):
    real = Path.is_symlink

    def denied(self):
        if "locked" in str(self):
            raise PermissionError(13, "Permission denied")
        return real(self)

    monkeypatch.setattr(Path, "is_symlink", denied)
    _one_line_error(capsys, ["report", "--quick", "--out", str(tmp_path / "locked" / "rep")],
                    "Permission denied")


def test_a_sweep_on_a_full_disk_leaves_no_folder(tmp_path, monkeypatch):
    import errno

    import scara_pin.core.io as sio

    real_write = os.write

    def full(fd, data):
        if data.endswith(b"\n") and data.strip().isdigit():  # the lock file's PID
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(sio.os, "write", full)
    scenario = parse_scenario({"name": "f", "base": {"robot": "rprr", "trajectory": "linear-1",
                                                     "controller": "pd", "t_end": 0.05}})
    with pytest.raises(OutputError, match="cannot lock .*No space left on device"):
        run_sweep(scenario, tmp_path / "sw", workers=1, figures=False)
    assert not (tmp_path / "sw").exists()


def test_a_folder_that_cannot_be_moved_aside_leaves_no_old_folder(tmp_path, monkeypatch):
    import errno

    import scara_pin.core.io as sio

    out = tmp_path / "rep"
    write_folder(out, lambda t: (t / "a.txt").write_text("a"), kind="report")
    real = os.rename

    def busy(src, dst):
        if Path(src) == out:  # a mount point: EBUSY
            raise OSError(errno.EBUSY, "Device or resource busy")
        return real(src, dst)

    monkeypatch.setattr(sio.os, "rename", busy)
    with pytest.raises(OutputError, match="busy"):
        write_folder(out, lambda t: (t / "a.txt").write_text("b"), kind="report", force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]
    assert (out / "a.txt").read_text() == "a"


# ------------------------------------------------------------------ bounds before work
def test_a_huge_scenario_is_refused_at_once_with_an_override(tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_text('name = "big"\n[base]\nrobot = "rprr"\ntrajectory = "linear-1"\n'
                   'controller = "pd"\n[monte_carlo]\nn = 9223372036854775807\n'
                   'uniform = { payload = [0.0, 1.0] }\n')
    t0 = time.perf_counter()
    _one_line_error(capsys, ["sweep", str(big), "--out", str(tmp_path / "o")],
                    "9.223e+18 runs", "--max-runs")
    grid = {"payload": [float(i) for i in range(1000)], "friction_scale": [0.5, 1.0, 2.0]}
    data = {"name": "g", "base": {"robot": "rprr", "trajectory": "linear-1",
                                  "controller": "pd"}, "grid": grid}
    with pytest.raises(ScenarioError, match="3000 runs, more than the limit of 100"):
        parse_scenario(data, max_runs=100)
    assert parse_scenario(data, max_runs=3000).count() == 3000
    assert time.perf_counter() - t0 < 20
    assert not (tmp_path / "o").exists()


def test_duplicate_grid_values_are_refused():
    with pytest.raises(ScenarioError, match="'payload' lists 1.0 twice"):
        parse_scenario({"name": "d", "base": {"robot": "rprr", "trajectory": "linear-1",
                                              "controller": "pd"},
                        "grid": {"payload": [1.0, 0.5, 1.0]}})


def test_tune_refuses_an_absurd_control_rate_before_any_work(capsys):
    _one_line_error(capsys, ["tune", "--controller", "pd", "--control-rate", "1e308"],
                    "--control-rate [Hz] must be at most 1e+09")


def test_a_long_run_is_animated_at_a_bounded_frame_rate():
    from scara_pin.viz.scene import MAX_FRAMES, animation_rate

    assert animation_rate(2.0) == 30.0
    assert animation_rate(2e6) * 2e6 <= MAX_FRAMES


# ------------------------------------------------------------------ inputs that crash or hang
def test_deeply_nested_scenario_and_gains_files(tmp_path, capsys):
    toml = tmp_path / "deep.toml"
    toml.write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    _one_line_error(capsys, ["sweep", str(toml)], "nested too deeply")
    gains = tmp_path / "deep.json"
    gains.write_text('{"kp": ' + "[" * 100_000 + "]" * 100_000 + "}")
    _one_line_error(capsys, ["simulate", "--robot", "rprr", "--trajectory", "linear-1",
                             "--controller", "pd", "--gains", str(gains)], "nested too deeply")


def test_a_fifo_or_a_device_as_gains_file_is_refused_at_once(tmp_path, capsys):
    fifo = tmp_path / "g.json"
    os.mkfifo(fifo)
    zero = tmp_path / "zero.json"
    zero.symlink_to("/dev/zero")
    for path in (fifo, zero):
        done = subprocess.run([sys.executable, "-m", "scara_pin.cli", "simulate", "--robot",
                               "rprr", "--trajectory", "linear-1", "--controller", "pd",
                               "--gains", str(path)], capture_output=True, text=True,
                              timeout=60)  # a hang fails here
        assert done.returncode == 2 and "is not a regular file" in done.stderr, done.stderr


def _gains_doc(**changes):
    doc = sp.THESIS_GAINS.as_dict()
    doc.update(changes)
    return doc


@pytest.mark.parametrize("changes, needle", [
    ({"kp": {"a": 1}}, "gain 'kp' must be a list of numbers"),
    ({"kp": ["1500", "2500", "1250", "750"]}, "gain 'kp' must be a list of numbers"),
    ({"kp": [True, True, True, True]}, "gain 'kp' must be a list of numbers"),
    ({"phi": "0.2"}, "gain 'phi' must be a list of numbers (or one number)"),
    ({"units": {"kp": "N mm/rad"}}, "'kp' is given in 'N mm/rad'"),
    ({"units": {"lam": "1/ms"}}, "'lam' is given in '1/ms'"),
    ({"units": {"phi": "deg/s"}}, "'phi' is given in 'deg/s'"),
    ({"units": {"kp": ["N m/rad", "N m/rad", "N m/rad", "N m/rad"]}},
     "'kp' is given in 'N m/rad' on joint 2"),  # rprr's joint 2 is the slider: N/m
])
def test_gains_files_of_wrong_types_or_units_are_refused(tmp_path, capsys, changes, needle):
    path = tmp_path / "g.json"
    path.write_text(json.dumps(_gains_doc(**changes)))
    _one_line_error(capsys, ["simulate", "--robot", "rprr", "--trajectory", "linear-1",
                             "--controller", "pd", "--t-end", "0.01", "--gains", str(path)],
                    needle)


def test_saved_gains_carry_per_joint_units_and_load_back(tmp_path):
    robot = sp.load_robot("rrpr")
    path = tmp_path / "g.json"
    sp.THESIS_GAINS.save(path, joint_units=robot.joint_units)
    units = json.loads(path.read_text())["units"]
    assert units["kp"] == ["N m/rad", "N m/rad", "N/m", "N m/rad"]
    assert units["kd"][2] == "N s/m" and units["ks"][2] == "N"
    assert sp.Gains.load(path, joint_units=robot.joint_units) == sp.THESIS_GAINS
    with pytest.raises(sp.ScaraPinError, match="on joint 2"):  # rprr's slider is joint 2
        sp.Gains.load(path, joint_units=sp.load_robot("rprr").joint_units)


def test_a_zero_joint_urdf_is_refused(tmp_path, capsys):
    path = _urdf(tmp_path, LINK.format(n="only", m=1.0))
    _one_line_error(capsys, ["dynamics", "--robot", str(path), "--q", "0"], "no moving joint")


def test_a_replay_checks_the_robot_that_ran(tmp_path, capsys):
    """A 6-joint URDF named rprr.urdf is recorded by its path and joint count, and
    `view --robot rprr --run` refuses it instead of crashing in Pinocchio."""
    from scara_pin.model.robot import example_robot_urdf

    fake = tmp_path / "rprr.urdf"
    fake.write_text(example_robot_urdf("ur5").read_text())
    traj = sp.joint_trajectory(np.zeros(6), np.full(6, 0.1), duration=0.05)
    run = sp.simulate(str(fake), traj, "pd")
    assert run.info.robot_source == str(fake) and run.info.n_joints == 6
    saved = tmp_path / "run.npz"
    run.save(saved)
    assert sp.SimulationResult.load(saved).info.robot_source == str(fake)
    _one_line_error(capsys, ["view", "--robot", "rprr", "--run", str(saved), "--html",
                             str(tmp_path / "v.html")], "with 6 joints, not of 'rprr'")


# ------------------------------------------------------------------ clean stops
#: A sweep that keeps two workers busy for several seconds (60 runs of 20 s each).
LONG_SWEEP = ('name = "s"\n[base]\nrobot = "rprr"\ntrajectory = "linear-1"\nt_end = 20.0\n'
              '[grid]\ncontroller = ["pd", "pd-smc", "apd-smc"]\n'
              f'payload = {[round(0.1 * k, 1) for k in range(20)]}\n')


def _sweep_proc(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(LONG_SWEEP)
    return subprocess.Popen([sys.executable, "-m", "scara_pin.cli", "sweep", str(scenario),
                             "--out", str(tmp_path / "o"), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_sigterm_to_a_sweep_prints_no_worker_traceback(tmp_path):
    proc = _sweep_proc(tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (tmp_path / "o" / "runs.jsonl").exists():
        time.sleep(0.05)
    time.sleep(1.0)  # the workers are computing
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143
    assert "Traceback" not in err and "ForkProcess" not in err, err


# ------------------------------------------------------------------ URDFs as another robot
@pytest.mark.parametrize("body, needle", [
    (_chain(1.0, 1.0) + _joint("loop", "l1", "l0"), "a cycle"),
    (LINK.format(n="a", m=1) + _joint("self", "a", "a"), "joins link 'a' to itself"),
    (LINK.format(n="a", m=1) + LINK.format(n="b", m=1) + LINK.format(n="c", m=1)
     + _joint("j1", "a", "b") + _joint("j2", "b", "c") + _joint("j3", "a", "c"),
     "child of two joints"),
    (_chain(1.0, 1.0, 1.0).replace('<child link="l2"/>',
                                   '<child link="l2"/><mimic joint="j1"/>'), "mimics joint"),
    (_chain(1.0, 1.0).replace('lower="-1" upper="1"', 'lower="0" upper="-2"'),
     "lower limit 0 above its upper limit -2"),
    (_chain(1.0, 1.0) + LINK.format(n="extra", m=-1.5)
     + _joint("weld", "l1", "extra", kind="fixed"), "link 'extra' has mass -1.5 kg"),
    (_chain(-10.0, 1.0), "link 'l0' has mass -10 kg"),
    (_chain(1.0, "nan"), "link 'l1' has mass nan kg"),
    ('<link name="a"><visual><geometry><mesh filename="/etc/passwd"/></geometry></visual>'
     '</link>' + LINK.format(n="b", m=1) + _joint("j", "a", "b"), "outside the URDF's package"),
    ('<link name="a"><visual><geometry><mesh filename="package://../../x.stl"/></geometry>'
     '</visual></link>' + LINK.format(n="b", m=1) + _joint("j", "a", "b"), "leaves its package"),
])
def test_urdfs_that_pinocchio_would_load_as_another_robot(tmp_path, capsys, body, needle):
    path = _urdf(tmp_path, body)
    _one_line_error(capsys, ["dynamics", "--robot", str(path), "--q", "0.1"], needle)


@pytest.mark.parametrize("text, needle", [
    ("", "not well-formed XML"),
    ("\x00\x01garbage", "not well-formed XML"),
    ("<html><body>404</body></html>", "its root element is <html>"),
    ('<?xml version="1.0"?><robot name="r"><link name="a">', "not well-formed XML"),
    ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
     '<robot name="r">&x;</robot>', "declares a DTD"),
])
def test_broken_urdf_files_give_exactly_one_stderr_line(tmp_path, text, needle):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    done = subprocess.run([sys.executable, "-m", "scara_pin.cli", "dynamics", "--robot",
                           str(path), "--q", "0"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and needle in done.stderr, done.stderr


# ------------------------------------------------------------------ bounds everywhere
@pytest.mark.parametrize("gravity", [float("inf"), -9.81, 1e308, "9.81"])
def test_load_robot_checks_gravity_for_any_urdf(gravity):
    with pytest.raises(sp.ScaraPinError, match="gravity"):
        sp.load_robot("ur5", gravity=gravity)
    with pytest.raises(sp.ScaraPinError, match="gravity"):
        sp.load_robot("rprr", gravity=gravity)


def test_dynamics_payload_bound_applies_outside_runspec(capsys):
    _one_line_error(capsys, ["dynamics", "--robot", "rprr", "--q", *Q, "--payload", "1e200"],
                    "payload [kg] must be at most 1000")


def test_runspec_checks_gains_at_construction():
    for bad in (123, "thesis", {"kp": 1}):
        with pytest.raises(ScaraPinTypeError, match="gains must be a Gains"):
            sp.RunSpec(gains=bad)
    with pytest.raises(TypeError, match="gains must be a Gains"):
        sp.RunSpec.from_params({"robot": "rprr", "trajectory": "linear-1",
                                "controller": "pd", "gains": 5})


def test_library_calls_name_the_argument_and_take_numpy_scalars():
    robot = sp.load_robot("rprr")
    with pytest.raises(sp.ScaraPinError, match="must be real"):
        sp.mass_matrix(robot, [1j, 0, 0, 0])
    with pytest.raises(TypeError, match="q"):
        sp.mass_matrix(robot, ["a", "b", "c", "d"])
    with pytest.raises(TypeError, match="theta4"):
        sp.ik(robot, [0.3, 0.1, 0.3], theta4="abc")
    with pytest.raises(TypeError, match="payload"):
        sp.load_robot("rprr", payload="abc")
    spec = sp.RunSpec(payload=np.float32(1.0), seed=np.int64(3))
    assert spec.payload == 1.0 and spec.seed == 3 and type(spec.seed) is int
    assert sp.load_robot("rprr", payload=np.float32(1.0)).params.payload == 1.0
    with pytest.raises(sp.ScaraPinError, match="at most 1000, got 1e\\+308"):
        sp.load_robot("rprr", payload=1e308)  # finite, and said so


def test_a_hidden_npz_name_is_refused(tmp_path, capsys):
    _one_line_error(capsys, ["simulate", "--robot", "rprr", "--trajectory", "linear-1",
                             "--controller", "pd", "--save", str(tmp_path / ".npz")],
                    "with a file name")
    assert list(tmp_path.iterdir()) == []


def test_a_missing_urdf_in_a_scenario_is_refused_at_parse():
    with pytest.raises(ScenarioError, match="no URDF file 'nowhere/robot.urdf'"):
        parse_scenario({"name": "u", "base": {"robot": "nowhere/robot.urdf",
                                              "trajectory": "linear-1", "controller": "pd"}})


def test_long_messages_are_cut(capsys):
    key = "k" * 1_000_000
    err = _run(capsys, ["sweep", "/nonexistent/" + key + ".toml"])[2]
    assert len(err) < 1000 and "more characters" in err


def test_the_viewer_warning_comes_after_the_bind(tmp_path):
    done = subprocess.run([sys.executable, "-m", "scara_pin.cli", "view", "--robot", "rprr",
                           "--trajectory", "linear-1", "--controller", "pd", "--host",
                           "192.0.2.77"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "listens on" not in done.stderr and done.stderr.count("\n") == 1, done.stderr


def test_a_report_folders_manifest_lists_its_files_with_their_sha256(tmp_path):
    rep = tmp_path / "rep"
    write_folder(rep, lambda t: (t / "a.txt").write_text("a"), kind="report")
    assert json.loads((rep / MARKER).read_text())["files"] == {  # SHA-256 of "a"
        "a.txt": "ca978112ca1bbdcafac231b39a23dc4da786eff8147c4e72b9807785afee48bb"}


def test_the_joint_quintics_acceleration_bound_is_its_true_peak():
    """QUINTIC_PEAK_ACCELERATION against the sampled quintic (Eq. 5.1), and the bound
    it sets: a duration just longer than the limit's is accepted, just shorter refused."""
    from scara_pin.motion.trajectory import MAX_JOINT_ACCELERATION, QUINTIC_PEAK_ACCELERATION

    dq, T = np.array([0.5, -2.0]), 1.7
    _, _, ddq = sp.joint_trajectory(np.zeros(2), dq, T).joint(np.linspace(0, T, 200_001))
    np.testing.assert_allclose(np.abs(ddq).max(axis=0) * T**2 / np.abs(dq),
                               QUINTIC_PEAK_ACCELERATION, rtol=1e-8)
    limit = np.sqrt(QUINTIC_PEAK_ACCELERATION * 2.0 / MAX_JOINT_ACCELERATION)
    sp.joint_trajectory([0.0], [2.0], limit * 1.001)
    with pytest.raises(sp.ScaraPinError, match="give a longer duration"):
        sp.joint_trajectory([0.0], [2.0], limit * 0.999)


def test_sigterm_inside_numbas_compiler_is_deferred_not_lost(monkeypatch):
    """A SIGTERM that lands inside llvmlite's C callback (a cold-cache compile) would be
    printed as an ignored traceback and lost; it is sent again until it lands in code
    that can stop."""
    import types

    import scara_pin.cli as cli

    sent = []
    monkeypatch.setattr(cli.os, "kill", lambda pid, sig: sent.append(sig))
    monkeypatch.setattr(cli, "_DEFER_S", 0.0)
    inner = types.SimpleNamespace(f_globals={"__name__": "llvmlite.binding.executionengine"},
                                  f_back=types.SimpleNamespace(
                                      f_globals={"__name__": "scara_pin.engine.fixed_step"},
                                      f_back=None))
    cli._terminate(signal.SIGTERM, inner)  # deferred: no raise
    deadline = time.monotonic() + 5
    while not sent and time.monotonic() < deadline:
        time.sleep(0.01)
    assert sent == [signal.SIGTERM]
    with pytest.raises(cli.Terminated):
        cli._terminate(signal.SIGTERM, inner.f_back)


def test_a_killed_dask_scheduler_gives_our_one_line_only(tmp_path):
    """Dask's own ERROR lines stay out of the sweep's stderr; ours says what happened."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    sched = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                               "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        scenario = tmp_path / "s.toml"
        scenario.write_text(LONG_SWEEP)
        sweep = subprocess.Popen([sys.executable, "-m", "scara_pin.cli", "sweep", str(scenario),
                                  "--out", str(tmp_path / "o"), "--dask", address],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not (tmp_path / "o" / "scenario.json").exists():
            time.sleep(0.1)
        time.sleep(2.0)  # the tasks are on the worker
        sched.kill()
        killed = time.monotonic()
        _, err = sweep.communicate(timeout=120)
        gave_up = time.monotonic() - killed
    finally:
        for p in (sched, worker):
            p.kill()
            p.wait()
    assert sweep.returncode == 2, err
    lines = [x for x in err.splitlines() if "error" in x.lower()]
    assert len(lines) == 1 and lines[0].startswith("scara-pin sweep: error:"), err
    assert "Traceback" not in err and "distributed." not in err, err
    # it says so within about 15 s of the scheduler's end (distributed alone took up to
    # about 50 s: the watchdog closes the client after DASK_LOST_S without an answer)
    assert gave_up < 25.0, (gave_up, err)


def test_gains_saved_for_a_slider_first_robot_load_back(tmp_path):
    """phi and sigma are one value for all joints: the unit save writes for them is read
    back whatever the first joint's kind; a unit list of the wrong length is refused."""
    gains = sp.Gains(kp=[10.0, 20.0], kd=[1.0, 2.0], ks=[0.0, 0.0], lam=[5.0, 5.0],
                     phi=0.2, sigma=1.0, name="two")
    path = tmp_path / "g.json"
    gains.save(path, joint_units=("m", "rad"))
    assert sp.Gains.load(path, joint_units=("m", "rad")) == gains
    doc = json.loads(path.read_text())
    doc["units"]["kp"] = ["N/m"]
    path.write_text(json.dumps(doc))
    with pytest.raises(sp.ScaraPinError, match="lists 1 units for 2 joints"):
        sp.Gains.load(path, joint_units=("m", "rad"))


@pytest.mark.parametrize("factor", [-1.0, -1e-9])
def test_a_negative_gain_scale_is_refused(factor):
    with pytest.raises(sp.ScaraPinError, match="gain_scale.kp"):
        sp.RunSpec(gain_scale={"kp": factor})


def test_a_scenarios_dotted_scale_keys_keep_their_fields_bounds():
    """A part's factor must be > 0 (a massless part is no robot); a gain's may be 0 (a law
    term switched off); both refuse a negative factor and a name, naming the key."""
    from scara_pin.sim.spec import SWEEP_PARAMETERS

    assert SWEEP_PARAMETERS["gain_scale.ks"](0) == 0.0
    assert SWEEP_PARAMETERS["inertia_scale.arm"](1.5) == 1.5
    for key, bad, needle in (("mass_scale.tool", 0.0, "must be > 0"),
                             ("nominal_mass_scale.arm", -1.0, "must be > 0"),
                             ("gain_scale.kp", -1.0, "must be >= 0"),
                             ("gain_scale.ki", "x", "must be a number")):
        with pytest.raises(sp.ScaraPinError, match=f"{key} {needle}"):
            SWEEP_PARAMETERS[key](bad)


def test_a_gains_file_names_lam_as_python_does_and_an_old_lambda_file_still_loads(tmp_path):
    """One name for the gain: files written now say 'lam' (format 3 on), the field's name;
    a format-2 file's 'lambda' (in the gains and in 'units') still loads, to the same
    gains."""
    from scara_pin.control.controller import THESIS_GAINS, Gains
    new = tmp_path / "new.json"
    THESIS_GAINS.save(new, joint_units=("rad", "m", "rad", "rad"))
    data = json.loads(new.read_text())
    assert data["scara_pin_gains"] >= 3 and "lam" in data and "lambda" not in data
    assert "lam" in data["units"] and "lambda" not in data["units"]
    old = dict(data, scara_pin_gains=2, units={("lambda" if k == "lam" else k): v
                                                for k, v in data["units"].items()})
    old["lambda"] = old.pop("lam")
    (tmp_path / "old.json").write_text(json.dumps(old))
    a, b = Gains.load(new), Gains.load(tmp_path / "old.json")
    for field in ("kp", "kd", "ks", "lam", "phi", "sigma"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert np.all(b.lam == THESIS_GAINS.lam)


def _per_joint_units_file(tmp_path, **changes) -> Path:
    """A gains file as ``tune --save`` writes it for rprr (per-joint units), changed."""
    path = tmp_path / "g.json"
    sp.THESIS_GAINS.save(path, joint_units=sp.load_robot("rprr").joint_units)
    doc = json.loads(path.read_text())
    doc.update(changes)
    path.write_text(json.dumps(doc))
    return path


_SIMULATE = ["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller",
             "apd-smc", "--t-end", "0.01"]


@pytest.mark.parametrize("gain, value, needle", [
    ("phi", 0, "phi (the boundary layer of sat(s / phi)) must be at least 1e-09 rad/s"),
    ("phi", -0.2, "gain phi must be >= 0 [rad/s, or m/s on a prismatic joint]"),
    ("phi", 1e-300, "phi (the boundary layer of sat(s / phi)) must be at least 1e-09 rad/s"),
    ("sigma", -1.0, "gain sigma must be >= 0 [N m/rad, or N/m on a prismatic joint]"),
])
def test_one_number_for_phi_or_sigma_beside_per_joint_units(tmp_path, capsys, gain, value,
                                                            needle):
    """One number for phi or sigma in a file whose units are per joint (as tune --save
    writes them): its value is checked (one line), not a TypeError from the units."""
    path = _per_joint_units_file(tmp_path, **{gain: value})
    _one_line_error(capsys, [*_SIMULATE, "--gains", str(path)], needle)


def test_one_number_for_phi_beside_per_joint_units_loads_for_every_joint(tmp_path):
    path = _per_joint_units_file(tmp_path, phi=0.3)
    gains = sp.Gains.load(path, joint_units=sp.load_robot("rprr").joint_units)
    np.testing.assert_array_equal(gains.phi, [0.3] * 4)
    doc = json.loads(path.read_text())
    doc["units"]["phi"] = ["rad/s", "rad/s", "rad/s", "rad/s"]  # joint 2 is a slider: m/s
    path.write_text(json.dumps(doc))
    with pytest.raises(sp.ScaraPinError, match="'phi' is given in 'rad/s' on joint 2"):
        sp.Gains.load(path, joint_units=sp.load_robot("rprr").joint_units)


def test_a_gains_file_with_both_lam_and_lambda_is_refused(tmp_path, capsys):
    path = _per_joint_units_file(tmp_path, **{"lambda": [50.0] * 4})
    _one_line_error(capsys, [*_SIMULATE, "--gains", str(path)],
                    "gives both 'lam' and 'lambda'", "keep one of them")


def test_gains_saved_with_the_defaults_load_on_a_robot_with_a_slider(tmp_path, capsys):
    """save() without joint units writes only the units that hold on every joint's kind,
    so the file runs on rprr (whose joint 2 is a slider) and on rrpr."""
    path = tmp_path / "g.json"
    sp.THESIS_GAINS.save(path)
    assert json.loads(path.read_text())["units"] == {"lam": "1/s"}
    for robot in ("rprr", "rrpr"):
        code, out, err = _run(capsys, ["simulate", "--robot", robot, "--trajectory",
                                       "linear-1", "--controller", "pd", "--t-end", "0.01",
                                       "--dt", "0.001", "--gains", str(path)])
        assert code == 0, err
    ct = tmp_path / "ct.json"
    sp.Gains.for_computed_torque(4).save(ct, acceleration=True)
    assert json.loads(ct.read_text())["units"] == {"kp": "1/s^2", "kd": "1/s", "lam": "1/s"}
    assert sp.Gains.load(ct, acceleration=True, joint_units=("rad", "m", "rad", "rad")).n == 4


# ------------------------------------------------ issue 30: new calls checked at the door
@pytest.mark.parametrize("call, needle", [
    (lambda r: sp.design_gains(r, control_rate=1e12), "control_rate [Hz] must be at most 1e+09"),
    (lambda r: sp.design_gains(r, error_bound={"deg": 1}), "error_bound must map a joint kind"),
    (lambda r: sp.design_gains(r, samples=0), "samples (configurations scanned) must be a whole"),
    (lambda r: sp.design_gains(r, samples=-3), "must be a whole number from 1 to 100,000"),
    (lambda r: sp.design_gains(r, samples=10**8), "must be a whole number from 1 to 100,000"),
    (lambda r: sp.closed_loop_poles(r, sp.Gains(kp=[1.0] * 6, kd=[1.0] * 6, ks=[0.0] * 6,
                                                lam=[1.0] * 6, phi=0.2, sigma=0.0), "pd",
                                    np.zeros(4)), "the gains are for 6 joints, rprr has 4"),
    (lambda r: sp.closed_loop_poles(r, None, "pd", np.zeros(4)), "gains must be a Gains"),
    (lambda r: sp.stability_map(r, sp.THESIS_GAINS, "pd", n=0), "n (configurations to scan)"),
    (lambda r: sp.stability_map(r, sp.THESIS_GAINS, "pd", n=-1), "n (configurations to scan)"),
    (lambda r: sp.stability_map(r, sp.THESIS_GAINS, "pd", n=10**8), "from 1 to 100,000"),
    (lambda r: sp.stability_map(r, sp.THESIS_GAINS, "pd", qs=np.full((2, 4), np.nan)),
     "qs contains NaN or inf"),
    (lambda r: sp.stability_map(r, sp.THESIS_GAINS, "pd", qs=np.zeros((0, 4))),
     "qs must hold 1 to 100,000 configurations, got 0"),
    (lambda r: sp.mass_matrix(r, np.full(4, 1e308)), "magnitude up to 1e+308, too large"),
    (lambda r: sp.mass_matrix(None, np.zeros(4)), "robot must be a Robot from sp.load_robot"),
    (lambda r: sp.mass_matrix("rprr", np.zeros(4)), "sp.load_robot('rprr')"),
    (lambda r: sp.gravity("rprr", np.zeros(4)), "sp.load_robot('rprr')"),
    (lambda r: sp.ik(r, np.zeros((3, 3)) + [0.3, 0.1, 0.3], theta4=[0.0, 1.0]),
     "theta4 must be one angle [rad] or one per point (3)"),
    (lambda r: sp.standard_cycle("rprr"), "sp.load_robot('rprr')"),
    (lambda r: sp.default_gains("rprr", "pd"), "sp.load_robot('rprr')"),
])
def test_library_calls_refuse_values_no_engineer_means(call, needle):
    with pytest.raises(sp.ScaraPinError) as info:
        call(sp.load_robot("rprr"))
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_the_actuator_sets_are_read_only_and_an_actuator_set_checks_its_roles():
    from scara_pin.model.actuators import ActuatorSet
    with pytest.raises(TypeError):
        sp.ACTUATOR_SETS["mine"] = None
    s = next(iter(sp.ACTUATOR_SETS.values()))
    with pytest.raises(sp.ScaraPinError, match="its tool must be an Actuator"):
        ActuatorSet("x", s.base, s.elbow, s.lift, None, "by hand")


@pytest.mark.parametrize("kw, needle", [({"fps": -30}, "fps"), ({"fps": 0}, "fps"),
                                         ({"fps": float("nan")}, "fps"),
                                         ({"spacing": float("nan")}, "spacing [m]")])
def test_show_refuses_a_frame_rate_or_spacing_no_one_means(kw, needle):
    run = sp.simulate("rprr", "linear-1", "pd", t_end=0.01, dt=1e-3)
    with pytest.raises(sp.ScaraPinError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        sp.show(run, **kw)


def test_a_nominal_model_of_another_robot_and_a_part_named_twice_are_refused():
    with pytest.raises(sp.ScaraPinError, match="needs a model of the same robot"):
        sp.simulate("rprr", "linear-1", "pd-gravity", nominal=sp.load_robot("rrpr"),
                    t_end=0.01)
    with pytest.raises(sp.ScaraPinError, match="names 'tool' twice"):
        sp.RunSpec(nominal_mass_scale=(("tool", 2.0), ("tool", 3.0)))


@pytest.mark.parametrize("signum, code, word", [(signal.SIGINT, 130, "interrupted"),
                                                (signal.SIGTERM, 143, "terminated")])
def test_a_signal_while_the_command_starts_is_one_line(signum, code, word):
    """During the imports (the first second of a command): one line, exit 130 or 143."""
    proc = subprocess.Popen([sys.executable, "-m", "scara_pin.cli", "cycle", "--robot",
                             "rprr"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(0.4)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, (out, err)
    assert err.count("\n") == 1 and word in err and "Traceback" not in err, err


#: An import that catches BaseException while it is interrupted, as trimesh does for its
#: optional parts: a KeyboardInterrupt raised inside it would be lost.
SWALLOWING_IMPORT = """import os, signal, time
try:
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.3)
except BaseException:
    caught = True
else:
    caught = False
"""


def test_a_signal_inside_an_import_that_swallows_it_still_ends_the_command(tmp_path):
    """The signal waits for the import to end, then ends the command: exit 130, one line.
    Raised inside the import, the module's ``except BaseException`` ate it (exit 0)."""
    (tmp_path / "swallows.py").write_text(SWALLOWING_IMPORT)
    script = ("import sys, time\n"
              "import scara_pin.cli as cli, scara_pin.parser as parser\n"
              "def build_parser():\n"
              "    import swallows\n"
              "    print('caught' if swallows.caught else 'not caught')\n"
              "    time.sleep(1.0)\n"
              "    raise SystemExit(0)\n"
              "parser.build_parser = build_parser\n"
              "sys.exit(cli.main([]))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60, env={**os.environ, "PYTHONPATH": str(tmp_path)})
    assert proc.stdout == "not caught\n", (proc.stdout, proc.stderr)
    assert proc.returncode == 130 and proc.stderr == "scara-pin: interrupted\n", proc


def test_a_signal_deferred_as_the_command_ends_is_not_sent_again(monkeypatch, capsys):
    """A signal deferred out of numba while the command ends is dropped with it: sent
    again after the handlers are restored, it would kill the process by the signal."""
    from scara_pin import cli

    sent = []
    monkeypatch.setattr(cli.os, "kill", lambda pid, signum: sent.append(signum))
    frame = eval("sys._getframe()", {"__name__": "numba.core.fake", "sys": sys})
    cli._terminate(signal.SIGINT, frame)  # inside numba: deferred, not raised
    assert cli._pending and cli._pending[0].is_alive()
    with pytest.raises(SystemExit):
        main(["no-such-command"])
    time.sleep(4 * cli._DEFER_S)
    assert sent == []


def test_a_reader_that_goes_away_ends_the_output_with_exit_0():
    proc = subprocess.Popen([sys.executable, "-m", "scara_pin.cli", "dynamics", "--robot",
                             "rprr", "--q", *Q], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # `| head -0`: the reader is gone before anything is written
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0, err
    assert err == ""


def test_a_closed_stderr_still_gives_the_json():
    done = subprocess.run(["bash", "-c", f"{sys.executable} -m scara_pin.cli dynamics "
                           f"--robot rprr --q {' '.join(Q)} --json 2>&-"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    assert "M" in json.loads(done.stdout)


@pytest.mark.parametrize("argv, needle", [
    (["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller", "apd-smcc"],
     "(did you mean 'apd-smc'?)"),
    (["simulate", "--robot", "rprr", "--trajectory", "circle", "--controller", "pd"],
     "(did you mean 'circle-2'?)"),
    (["simulate", "--robot", "rppr", "--trajectory", "linear-1", "--controller", "pd"],
     "(did you mean 'rrpr'?)"),
    (["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller", "pd",
      "--t-end", "0.0001", "--dt", "0.001"], "shorter than one step"),
])
def test_a_mistyped_name_gets_the_nearest_and_a_run_shorter_than_a_step_is_refused(
        argv, needle):
    done = subprocess.run([sys.executable, "-m", "scara_pin.cli", *argv], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2, done
    assert done.stderr.count("\n") == 1 and needle in done.stderr, done.stderr


def test_a_mistyped_scenario_key_gets_the_nearest(tmp_path):
    with pytest.raises(ScenarioError, match=r"unknown parameter 'trajectry' \(did you mean "
                                            r"'trajectory'\?\)"):
        parse_scenario({"base": {"trajectry": "linear-1"}}, source="s.toml")
