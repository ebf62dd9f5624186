"""Metrics against hand computations."""

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.metrics.tracking import (
    chattering,
    contour_error,
    flat_metrics,
    joint_error,
    missed_joints,
    missed_words,
    point_to_polyline,
    task_rms,
    torque,
    yaw_error,
)
from scara_pin.sim.result import SimulationResult
from scara_pin.sim.spec import RunInfo


def brute_distance(p, poly):
    a, b = poly[:-1], poly[1:]
    ab = b - a
    w = np.clip(((p - a) * ab).sum(1) / (ab**2).sum(1), 0, 1)
    return np.sqrt(((a + w[:, None] * ab - p) ** 2).sum(1)).min()


def test_point_to_polyline_equals_brute_force():
    rng = np.random.default_rng(7)
    s = np.linspace(0, 1, 500)
    poly = np.column_stack([np.cos(6 * s), np.sin(6 * s), s])  # a helix
    pts = poly[rng.integers(0, 500, 300)] + rng.normal(0, 0.01, (300, 3))
    d = point_to_polyline(pts, poly)
    np.testing.assert_allclose(d, [brute_distance(p, poly) for p in pts], atol=1e-15)


def test_point_to_polyline_finds_a_far_leg_of_the_path():
    """A hairpin: each point lies beside the outbound leg in time, but nearer the return
    leg; and points beyond both ends. The nearest segment is found wherever it is."""
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, 801)
    poly = np.vstack([np.column_stack([x, 0 * x, 0 * x]),
                      np.column_stack([x[::-1], 0 * x + 0.01, 0 * x])])
    pts = np.column_stack([rng.uniform(0, 1, 1601), np.full(1601, 0.009),
                           rng.normal(0, 1e-3, 1601)])
    pts[:5] = [[-0.1, 0.0, 0.0], [1.2, 0.005, 0.0], [0.5, 0.3, 0.0], [0.0, 0.01, 0.2],
               [1.0, 0.0, -0.1]]
    d = point_to_polyline(pts, poly)
    np.testing.assert_allclose(d, [brute_distance(p, poly) for p in pts], atol=1e-15)
    assert np.all(d[5:] < 0.005)  # the return leg, not the outbound one at >= 0.009 m


def fake_result(n=101, u=None, tool_lag=0.0, duration=1.0):
    """Joint 2 oscillates 0.01 m about its reference; the tool turns 2 pi, ``tool_lag``
    (a fraction) behind; over ``duration`` seconds."""
    t = np.linspace(0, duration, n)
    q = np.zeros((n, 4))
    qd = np.zeros((n, 4))
    qd[:, 1] = 0.01 * np.sin(2 * np.pi * t)
    qd[:, 3] = 2 * np.pi * t
    q[:, 3] = (1 - tool_lag) * 2 * np.pi * t
    if u is None:
        u = np.column_stack([-np.ones(n), np.linspace(0, 2, n), np.sin(t), np.zeros(n)])
        u[0] = 0.0
    p_ref = np.column_stack([t, np.zeros(n), np.zeros(n)])
    p = p_ref + np.array([0.0, 0.002, 0.0])
    info = RunInfo(robot="rprr", joint_names=("j1", "j2", "j3", "j4"),
                   joint_units=("rad", "m", "rad", "rad"), preset="thesis", payload_kg=0.0,
                   gravity=9.81, trajectory="fake", controller="pd", gains={},
                   torque_limit=None, speed_limit=None, actuators=None,
                   friction="none", friction_params={},
                   reference="analytic", task_frame="urdf", conventions="physical",
                   integrator="ros2", plant="pinocchio", dt=0.01, substeps=1, store_every=1,
                   steps=n - 1, control_rate=None, noise_q=[0.0] * 4, noise_dq=[0.0] * 4,
                   seed=0, wall_time_s=0.0, closest_sin_elbow=None)
    return SimulationResult(t=t, q=q, dq=q, q_ref=qd, dq_ref=q, u=u, tau_hat=q, friction=q,
                            p=p, p_ref=p_ref, yaw=q[:, 3].copy(), yaw_ref=qd[:, 3].copy(),
                            info=info)


def test_metrics_by_hand():
    r = fake_result()
    je = joint_error(r)
    e2 = 0.01 * np.sin(2 * np.pi * r.t)
    assert je["mean"][1] == pytest.approx(e2.mean())
    assert je["sd"][1] == pytest.approx(e2.std(ddof=1))
    tq = torque(r)
    assert tq["max"][0] == 0.0 and tq["peak_abs"][0] == 1.0  # u(0) = 0, then u = -1
    assert tq["max"][1] == pytest.approx(2.0)
    c = contour_error(r)
    assert c["mean"] == pytest.approx(0.002) and c["max"] == pytest.approx(0.002)


@pytest.mark.parametrize("lag", [0.0, 0.02, 0.8])
def test_the_yaw_error_counts_turns_and_a_lagging_tool_misses(lag):
    """The tool 0.8 turn behind at the end is 0.8 x 2 pi rad off (unwrapped), not the
    -0.2 x 2 pi a wrapped angle would give; its joint is flagged as missing its
    reference beyond 0.1 rad, and 2 % of a turn (0.126 rad at the end) is too."""
    r = fake_result(tool_lag=lag)
    ye = yaw_error(r)
    e = lag * 2 * np.pi * r.t
    assert ye["max_abs"] == pytest.approx(lag * 2 * np.pi)
    assert ye["mean"] == pytest.approx(e.mean()) and ye["rms"] == pytest.approx(
        np.sqrt((e**2).mean()))
    assert missed_joints(r) == ([] if lag == 0 else [4])
    values, units = flat_metrics(r)
    assert values["yaw_max"] == pytest.approx(lag * 2 * np.pi) and units["yaw_max"] == "rad"
    assert values["missed_joints"] == (0 if lag == 0 else 1)


def test_chattering_is_the_variation_of_bin_means_per_second():
    """One period of sin: total variation close to 4 (the bin means of a hand count); a
    +-1 oscillation at the step scale averages out in every 5 ms bin, so it
    adds nothing, where the raw samples' variation would be 2 per sample."""
    n = 4001  # 0.25 ms samples over 1 s
    t = np.linspace(0, 1, n)
    fast = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    u = np.column_stack([np.sin(2 * np.pi * t), fast, np.linspace(0, 2, n), np.zeros(n)])
    c = chattering(fake_result(n, u))
    # by hand: 20 samples per 5 ms bin, the sample at t = 1 s alone in the last bin
    means = np.r_[u[:4000, 0].reshape(200, 20).mean(axis=1), u[4000, 0]]
    assert c[0] == pytest.approx(np.abs(np.diff(means)).sum(), rel=1e-12)
    assert c[0] == pytest.approx(4.0, rel=0.01)
    assert c[1] < 0.01 * 2 * (n - 1)  # the raw variation would be 8000 per second
    assert c[2] == pytest.approx(2.0, rel=1e-2)
    assert c[3] == 0.0


def test_chattering_is_per_second_of_the_run():
    """The same sine's total variation (4) over a 2 s run is 2 per second."""
    n = 8001  # 0.25 ms samples over 2 s
    t = np.linspace(0, 2, n)
    u = np.column_stack([np.sin(np.pi * t), np.zeros(n), np.zeros(n), np.zeros(n)])
    assert chattering(fake_result(n, u, duration=2.0))[0] == pytest.approx(2.0, rel=0.01)


def test_the_task_rms_is_the_rms_of_the_distance_by_hand():
    """p = p_ref + (0, 2 mm, 0): the distance is 2 mm at every sample, so is its RMS."""
    assert task_rms(fake_result()) == pytest.approx(0.002, rel=1e-12)


def test_a_slider_5_mm_behind_misses_its_reference():
    import dataclasses
    r = fake_result()
    q_ref = r.q_ref.copy()
    q_ref[:, 1] += 0.005  # joint 2 (m): max |e| about 0.015 m > 0.01 m
    assert 2 in missed_joints(dataclasses.replace(r, q_ref=q_ref))
    q_ref[:, 1] = r.q_ref[:, 1] * 0.5  # max |e| 0.005 m: within
    assert 2 not in missed_joints(dataclasses.replace(r, q_ref=q_ref))


def test_the_missed_joints_are_written_as_a_table_writes_them():
    """The joints a run misses, comma-separated (1-based), or "-" for none (by hand)."""
    import dataclasses
    r = fake_result()
    q = r.q.copy()
    q[:, 0] += 0.5  # joint 1 (rad) 0.5 rad behind, joint 4 too
    q[:, 3] += 0.5
    missing = dataclasses.replace(r, q=q)
    assert missed_joints(missing) == [1, 4] and missed_words(missing) == "1, 4"
    assert missed_joints(r) == [] and missed_words(r) == "-"


def test_a_run_s_figure_has_equal_3d_axes_and_its_powers_of_ten_in_the_titles():
    """run.plot(): the tool path on one scale in x, y and z (a circle tracked to 0.7 mm
    looks round, not stretched over a 1e-4 m x range), and tick labels in units of the
    power of ten its title names (no "1e-3" offset text over the title)."""
    import matplotlib

    matplotlib.use("Agg")
    r = sp.simulate("rprr", "circle-2", "apd-smc", warn=False)
    fig = r.plot()
    fig.canvas.draw()
    ax3 = next(a for a in fig.axes if a.name == "3d")
    spans = [np.ptp(lim) for lim in (ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim())]
    np.testing.assert_allclose(spans, spans[0], rtol=1e-9)
    p = r.task_positions()[0]
    assert spans[0] >= np.ptp(p, axis=0).max()
    e1 = next(a for a in fig.axes if a.get_title().startswith("error e1"))
    peak = np.abs(r.e[:, 0]).max()
    k = int(np.floor(np.log10(peak)))
    assert e1.get_title().endswith(f"(x 1e{k})")
    assert not e1.yaxis.get_offset_text().get_text()
    tick = e1.get_yticks()[-1]
    label = e1.yaxis.get_major_formatter()(tick, 0)
    assert float(label) == pytest.approx(tick / 10.0**k, rel=1e-2)
    u2 = next(a for a in fig.axes if a.get_title().startswith("torque u2"))
    assert u2.get_title() == "torque u2 [N]"  # 0.01 <= |u| < 1000: plain ticks


def test_flat_metrics_name_each_joint_by_its_role_with_its_own_unit():
    """rprr's joint 2 is the lift: 0.01 m sin about its reference gives RMS 0.01/sqrt(2) m
    (by hand) in e_lift_rms [m], and its force u = 0..2 N peaks at 2 N in u_lift_peak [N];
    a robot of another name is by joint number."""
    import dataclasses

    r = fake_result(n=20001)
    values, units = flat_metrics(r)
    assert values["e_lift_rms"] == pytest.approx(0.01 / np.sqrt(2), rel=1e-3)
    assert units["e_lift_rms"] == "m" and units["e_elbow_rms"] == "rad"
    assert values["u_lift_peak"] == pytest.approx(2.0) and units["u_lift_peak"] == "N"
    assert values["u_base_peak"] == pytest.approx(1.0) and units["u_base_peak"] == "N m"
    assert values["e_base_rms"] == 0.0 and "e2_rms" not in values
    other = dataclasses.replace(r, info=dataclasses.replace(r.info, robot="double_pendulum"))
    v2, u2 = flat_metrics(other)
    assert v2["e_joint2_rms"] == values["e_lift_rms"] and u2["e_joint2_rms"] == "m"


def test_every_panel_of_a_study_figure_names_its_lines_and_coinciding_lines_differ():
    """Three controllers in one figure: each 2-D panel has a legend with the three, the
    3-D panel adds the reference; the runs' lines differ in dash and width, so lines that
    coincide stay visible."""
    from matplotlib.figure import Figure

    from scara_pin.sim.figures import plot_runs

    runs = [sp.simulate("rprr", "linear-1", c, t_end=0.1) for c in ("pd", "pd-smc", "apd-smc")]
    fig = Figure(figsize=(12, 8))
    plot_runs(fig, runs)
    flat = [ax for ax in fig.axes if ax.name != "3d"]
    assert len(flat) == 4 + 4 + 3
    for ax in flat:
        assert [t.get_text() for t in ax.get_legend().get_texts()] == \
            ["pd", "pd-smc", "apd-smc"]
        styles = {(line.get_linestyle(), line.get_linewidth()) for line in ax.lines}
        assert len(styles) == 3
    (ax3,) = [ax for ax in fig.axes if ax.name == "3d"]
    assert "reference" in [t.get_text() for t in ax3.get_legend().get_texts()]
