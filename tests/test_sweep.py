"""Sweeps: scenario validation, pool vs Dask, resume after a kill, seeded Monte Carlo."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from scara_pin.control.controller import THESIS_GAINS
from scara_pin.core.errors import ScaraPinError
from scara_pin.sim.simulate import simulate
from scara_pin.sweeps.summary import MIXED_UNIT, results_table
from scara_pin.sweeps.sweep import (
    ScenarioError,
    load_scenario,
    parse_scenario,
    read_results,
    run_id,
    run_sweep,
)

SMALL = """
name = "small"
[base]
robot = "rprr"
trajectory = "linear-1"
conventions = "physical"
t_end = 0.1
[grid]
controller = ["pd", "apd-smc"]
payload = [0.0, 1.5]
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def rows_of(out):
    """results.csv as dicts keyed by column name (the header's units stripped)."""
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    return [{k.split(" [")[0]: v for k, v in r.items()} for r in rows]


def test_grid_on_a_pool_and_on_dask_give_identical_tables(tmp_path):
    from distributed import LocalCluster

    scenario = load_scenario(write(tmp_path, SMALL))
    run_sweep(scenario, tmp_path / "pool", workers=2, figures=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        run_sweep(scenario, tmp_path / "dask", dask=cluster.scheduler_address, figures=False)
    pool, dask = rows_of(tmp_path / "pool"), rows_of(tmp_path / "dask")
    assert len(pool) == 4 and all(r["status"] == "ok" for r in pool)
    assert pool == dask
    # the table agrees with a direct run
    direct = simulate("rprr", "linear-1", "apd-smc", payload=1.5, t_end=0.1)
    row = next(r for r in pool if r["controller"] == "apd-smc" and r["payload"] == "1.5")
    from scara_pin.metrics.tracking import joint_error

    assert float(row["e_lift_mean"]) == pytest.approx(joint_error(direct)["mean"][1],
                                                      rel=1e-12)  # rprr's joint 2


def test_resume_after_a_kill_loses_nothing_and_repeats_nothing(tmp_path):
    # 10 runs of 20 s, about 0.2 s each: long enough to be killed in the middle
    text = SMALL.replace('payload = [0.0, 1.5]', 'payload = [0.0, 0.5, 1.0, 1.5, 2.0]') \
        .replace("t_end = 0.1", "t_end = 20.0")
    path = write(tmp_path, text)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "scara_pin.cli", "sweep", str(path), "--out", str(out),
           "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    jsonl = out / "runs.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if jsonl.is_file() and len(jsonl.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    first = [json.loads(x)["id"] for x in jsonl.read_text().splitlines() if x.strip()]
    assert 3 <= len(first) < 10, "the sweep was not interrupted in the middle"
    assert not (out / "results.csv").exists()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{len(set(first))} already done, {10 - len(set(first))} to run" in done.stderr
    ids = [json.loads(x)["id"] for x in jsonl.read_text().splitlines()]
    assert len(ids) == 10 and len(set(ids)) == 10  # none lost, none twice
    assert ids[:len(first)] == first
    assert len(rows_of(out)) == 10


def test_a_torn_last_line_is_dropped(tmp_path):
    scenario = load_scenario(write(tmp_path, SMALL))
    out = tmp_path / "o"
    run_sweep(scenario, out, workers=1, figures=False)
    lines = (out / "runs.jsonl").read_text().splitlines()
    (out / "runs.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][:40])
    with pytest.warns(UserWarning, match=r"skipped 1 damaged line\(s\) \(line 3\)"):
        run_sweep(scenario, out, workers=1, figures=False)
    ids = [json.loads(x)["id"] for x in (out / "runs.jsonl").read_text().splitlines()]
    assert sorted(ids) == sorted({run_id(p) for p in scenario.runs()})


def test_garbage_in_the_middle_of_the_records_is_skipped_with_a_warning(tmp_path):
    scenario = load_scenario(write(tmp_path, SMALL))
    out = tmp_path / "o"
    run_sweep(scenario, out, workers=1, figures=False)
    lines = (out / "runs.jsonl").read_bytes().splitlines()
    damaged = lines[:1] + [b"\xff\xfe\x00garbage{"] + lines[2:]
    (out / "runs.jsonl").write_bytes(b"\n".join(damaged) + b"\n")
    with pytest.warns(UserWarning, match=r"line 2\)"):
        run_sweep(scenario, out, workers=1, figures=False)
    assert len(rows_of(out)) == 4


def test_a_damaged_scenario_json_is_a_clear_error(tmp_path):
    scenario = load_scenario(write(tmp_path, SMALL))
    out = tmp_path / "o"
    run_sweep(scenario, out, workers=1, figures=False)
    (out / "scenario.json").write_bytes(b"{not json")
    with pytest.raises(ScaraPinError, match="scenario.json is missing or damaged"):
        run_sweep(scenario, out, workers=1, figures=False)


@pytest.mark.parametrize("name", ["../../x", "/abs/x", "a/b", "..", ""])
def test_a_scenario_name_is_a_plain_name(tmp_path, name):
    with pytest.raises(ScenarioError, match="plain name"):
        parse_scenario({"name": name, "base": {"robot": "rprr", "trajectory": "linear-1",
                                               "controller": "pd"}})


def test_a_scenario_that_is_not_utf8_is_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenario(path)


def test_seeded_monte_carlo_is_reproducible(tmp_path):
    text = SMALL + """
[monte_carlo]
n = 3
seed = 11
uniform = { friction_scale = [0.5, 2.0] }
normal = { "mass_scale.tool" = [1.0, 0.1] }
"""
    a = load_scenario(write(tmp_path, text, "a.toml")).runs()
    b = load_scenario(write(tmp_path, text, "b.toml")).runs()
    c = load_scenario(write(tmp_path, text.replace("seed = 11", "seed = 12"), "c.toml")).runs()
    assert len(a) == 4 * 3 and a == b and a != c
    assert all(0.5 <= r["friction_scale"] <= 2.0 for r in a)
    ra = run_sweep(load_scenario(write(tmp_path, text, "a.toml")), tmp_path / "ra", workers=2,
                   figures=False)
    rb = run_sweep(load_scenario(write(tmp_path, text, "b.toml")), tmp_path / "rb", workers=1,
                   figures=False)
    assert rows_of(ra.folder) == rows_of(rb.folder)


def test_a_failed_run_is_recorded_and_the_rest_go_on(tmp_path):
    text = SMALL.replace('payload = [0.0, 1.5]', 'control_rate = [500.0]') \
        .replace('controller = ["pd", "apd-smc"]', 'controller = ["pd"]')
    text = text.replace("[grid]", "[grid]\ntrajectory = [\"linear-1\"]\n")
    out = tmp_path / "f"
    run_sweep(load_scenario(write(tmp_path, text)), out, workers=1)
    rows = rows_of(out)
    assert rows[0]["status"] == "diverged" and "diverged at t =" in rows[0]["error"]
    summary = (out / "summary.md").read_text()
    assert "0/1 (unstable)" in summary


def test_existing_folder_of_another_scenario_is_refused(tmp_path):
    out = tmp_path / "x"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    with pytest.raises(Exception, match="choose another --out"):
        run_sweep(load_scenario(write(tmp_path, SMALL)), out, workers=1)
    assert (out / "mine.txt").read_text() == "keep"


@pytest.mark.parametrize("text, message", [
    ("[grid]\npaylod = [1.0]", r"\[grid\]: unknown parameter 'paylod'"),
    ("[base]\nrobot = 'rprr'\ntrajectory = 'linear-1'\ncontroller = 'pd'\npayload = -1",
     r"\[base\]: parameter 'payload': payload must be >= 0"),
    ("[base]\nrobot = 'rppr'",
     r"parameter 'robot': unknown robot 'rppr' \(did you mean 'rrpr'\?\): expected one of "
     r"rprr, rrpr"),
    ("[grid]\ncontroller = 'pd'", r"parameter 'controller' must be a non-empty list"),
    ("[base]\nrobot = 'rprr'\n[grid]\ncontroller = ['pd']", r"'trajectory' is set in neither"),
    ("[monte_carlo]\nn = 0", r"\[monte_carlo\]: 'n' must be an integer >= 1"),
    ("[monte_carlo]\nn = 2\nuniform = { payload = [1.0] }", r"'payload' must be \[low, high\]"),
    ("[bse]\nrobot = 'rprr'", r"unknown section or key 'bse'"),
    ("[monte_carlo]\nn = 2\nchoice = { robot = ['rprr', 'scara'] }",
     r"\[monte_carlo\]\.choice: parameter 'robot': unknown robot 'scara'"),
    ("robot = [", "not valid TOML"),
])
def test_malformed_scenarios_name_the_field(tmp_path, text, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario(write(tmp_path, text))


def test_sampled_data_control_approaches_the_continuous_result():
    """Soft gains (the thesis's / 1000; the study's own need > 1 MHz, see the sweep
    'controller-rate'): the zero-order-hold error shrinks as the rate grows."""
    g = THESIS_GAINS.replace(kp=THESIS_GAINS.kp / 1000, kd=THESIS_GAINS.kd / 1000,
                             ks=THESIS_GAINS.ks / 1000, sigma=2.0)
    # the same plant step (10 us) everywhere, so only the controller's rate differs
    kw = dict(gains=g, warn=False, t_end=0.1, friction="none", dt=1e-5)
    cont = simulate("rprr", "linear-1", "pd-smc", **kw)
    errs = []
    for rate in (1e4, 1e5):
        r = simulate("rprr", "linear-1", "pd-smc", control_rate=rate, **kw)
        np.testing.assert_allclose(r.t, cont.t)
        errs.append(np.abs(r.q - cont.q).max())
    assert errs[1] < 0.3 * errs[0]  # first order in the sample period: ~0.1
    assert errs[1] < 1e-6


def test_parse_scenario_expands_dotted_scales():
    s = parse_scenario({"base": {"robot": "rrpr", "trajectory": "circle-2",
                                 "controller": "pd", "mass_scale": {"tool": 2.0}},
                        "grid": {"gain_scale": {"kd": [0.5, 1.0]}}})
    runs = s.runs()
    assert [r["gain_scale.kd"] for r in runs] == [0.5, 1.0]
    assert all(r["mass_scale.tool"] == 2.0 for r in runs)


def test_sweep_cli(tmp_path, capsys):
    from scara_pin.cli import main

    out = tmp_path / "cli"
    assert main(["sweep", str(write(tmp_path, SMALL)), "--out", str(out), "--workers", "1",
                 "--quiet"]) == 0
    assert (out / "results.json").is_file() and (out / "figures" / "distributions.png").is_file()
    assert (out / "figures" / "worst_cases.png").stat().st_size > 5000
    assert main(["sweep", str(tmp_path / "missing.toml")]) == 2
    assert "no scenario file" in capsys.readouterr().err


def test_shipped_scenarios_parse():
    root = Path(__file__).resolve().parent.parent / "scenarios"
    for path in root.glob("*.toml"):
        assert load_scenario(path).runs()


def test_results_json_carries_units_and_nulls(tmp_path):
    scenario = load_scenario(write(tmp_path, SMALL))
    out = tmp_path / "o"
    run_sweep(scenario, out, workers=1, figures=False)
    data = json.loads((out / "results.json").read_text())
    assert data["units"]["e_lift_mean"] == "m"
    assert data["units"]["u_base_chattering"] == "N m/s"
    assert data["rows"][0]["error"] is None  # missing numbers and texts are null
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert {"payload [kg]", "e_lift_mean [m]", "e_base_rms [rad]", "u_lift_peak [N]",
            "u_base_chattering [N m/s]", "contour_mean [m]", "status"} <= set(header)


def test_sweep_results_load_again_and_plot(tmp_path):
    from matplotlib.figure import Figure

    scenario = load_scenario(write(tmp_path, SMALL))
    res = run_sweep(scenario, tmp_path / "o", workers=1, figures=False)
    again = read_results(tmp_path / "o")
    assert again.columns == res.columns and again.rows == res.rows
    assert again.units == res.units and res.unit("e_lift_rms") == "m"
    assert res.column("payload") == [r["payload"] for r in res.records()]
    assert "4 runs, 4 ok" in repr(res)
    fig = res.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    counts = [sum(len(line.get_xdata()) for line in ax.lines) for ax in fig.axes]
    assert counts == [4, 4]  # every run is a point in each panel
    with pytest.raises(ScaraPinError, match="no column 'nope'"):
        res.column("nope")
    with pytest.raises(ScaraPinError, match="holds no sweep results"):
        read_results(tmp_path)


def test_a_sweep_over_both_robots_names_joint_columns_by_role_with_one_unit_each(tmp_path):
    """The lift is joint 2 of rprr and joint 3 of rrpr: its column holds metres for both,
    the elbow's radians for both, and the summary ranks by the tool's contour error [m]."""
    text = SMALL.replace('payload = [0.0, 1.5]', 'robot = ["rprr", "rrpr"]')
    res = run_sweep(load_scenario(write(tmp_path, text)), tmp_path / "o", workers=1)
    assert MIXED_UNIT not in res.units.values()
    for column, unit in (("e_lift_rms", "m"), ("e_elbow_rms", "rad"), ("u_lift_peak", "N"),
                         ("u_elbow_peak", "N m"), ("u_tool_chattering", "N m/s")):
        assert res.unit(column) == unit
        assert (res.unit(column, "rprr"), res.unit(column, "rrpr")) == (unit, unit)
        assert list(res.groups(column)) == [None]  # one unit: compared across robots
    lift = {r["robot"]: r["e_lift_rms"] for r in res.ok_rows() if r["controller"] == "pd"}
    for robot, k in (("rprr", 1), ("rrpr", 2)):  # the lift's own joint of each robot
        direct = simulate(robot, "linear-1", "pd", t_end=0.1)
        from scara_pin.metrics.tracking import joint_error

        assert lift[robot] == pytest.approx(joint_error(direct)["rms"][k], rel=1e-12)
    fig = res.plot()
    assert [ax.get_ylabel() for ax in fig.axes] == ["mean contour error [m]",
                                                    "RMS yaw error of the tool [rad]"]
    summary = (tmp_path / "o" / "summary.md").read_text()
    assert summary.count("## Worst cases") == 1
    assert "mean contour error [m]" in summary
    assert "peak abs u of the lift [N]" in summary and "peak abs u of the elbow [N m]" in summary
    assert read_results(tmp_path / "o").robot_units == res.robot_units


def test_robots_whose_joint_kinds_differ_by_number_get_the_mixed_unit_and_one_group_each():
    """Columns by joint number (robots that are not the SCARAs) whose unit differs between
    two robots are never compared: MIXED_UNIT, and one group per robot."""
    from scara_pin.sweeps.scenario import Scenario

    scenario = Scenario("two", {"controller": "pd"}, {"robot": ["ur5", "double_pendulum"]}, None)
    runs = scenario.runs()
    records = {}
    for params, unit, value in zip(runs, ("m", "rad"), (1e-3, 2e-3), strict=True):  # as if
        records[run_id(params)] = {"id": run_id(params), "inputs": params, "status": "ok",
                                   "metrics": {"e_joint1_rms": value, "contour_mean": value},
                                   "units": {"e_joint1_rms": unit, "contour_mean": "m"},
                                   "error": ""}
    res = results_table(scenario, records, Path("."))
    assert res.unit("e_joint1_rms") == MIXED_UNIT
    assert (res.unit("e_joint1_rms", "ur5"),
            res.unit("e_joint1_rms", "double_pendulum")) == ("m", "rad")
    assert {k: [r["robot"] for r in v] for k, v in res.groups("e_joint1_rms").items()} == \
        {"ur5": ["ur5"], "double_pendulum": ["double_pendulum"]}
    assert list(res.groups("contour_mean")) == [None]


def test_records_named_by_joint_number_are_run_again():
    from scara_pin.sweeps.sweep import record_problem

    params = {"robot": "rprr"}
    rec = {"id": run_id(params), "inputs": params, "status": "ok", "error": "",
           "metrics": {"e2_rms": 1e-3}, "units": {"e2_rms": "m"}}
    assert "joint number" in record_problem(rec)
    rec["metrics"], rec["units"] = {"e_lift_rms": 1e-3}, {"e_lift_rms": "m"}
    assert record_problem(rec) is None
