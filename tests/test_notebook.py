"""What a notebook shows: results, tables, sweeps and comparisons as HTML tables with
units, and sp.show's self-contained animation."""

import html as html_lib
import re

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.core.document import Table
from scara_pin.sweeps.sweep import parse_scenario, run_sweep


@pytest.fixture(scope="module")
def run():
    return sp.simulate("rprr", "linear-1", "pd", t_end=0.2)


def cells(html: str) -> list[list[str]]:
    return [[html_lib.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row)]
            for row in re.findall(r"<tr>(.*?)</tr>", html) if "<td" in row]


def test_a_result_renders_its_errors_per_joint_with_units(run):
    h = run._repr_html_()
    rows = cells(h)
    assert [r[0] for r in rows] == list(run.info.joint_names)
    assert [r[1] for r in rows] == list(run.info.joint_units)
    e = run.q_ref - run.q
    # the RMS column, by hand
    np.testing.assert_allclose([float(r[4]) for r in rows], np.sqrt((e**2).mean(axis=0)),
                               rtol=1e-3)
    assert "RMS tool position error" in h and "rad" in h


def test_a_table_a_comparison_and_a_sweep_render_as_html(tmp_path):
    t = Table("t", ["a", "b [m]"], [["x", 1.5]], "cap", units=[None, "m"])
    assert t._repr_html_() == t.html() and "<table>" in t._repr_html_()
    c = sp.compare("rprr-code", n_samples=20)
    assert len(cells(c._repr_html_())) == len(c.disagreements())
    scenario = parse_scenario({"name": "nb", "base": {"robot": "rprr", "trajectory": "linear-1",
                                                      "t_end": 0.05},
                               "grid": {"controller": ["pd", "pd-smc"]}})
    res = run_sweep(scenario, tmp_path / "sweep", workers=1, figures=False)
    h = res._repr_html_()
    assert len(cells(h)) == 2 and "e_lift_rms" in h


def test_show_plays_the_animation_inline_without_a_server(run):
    out = sp.show(run)
    assert "<iframe" in out.data and "srcdoc" in out.data
    with pytest.raises(sp.ScaraPinError, match="SimulationResult"):
        sp.show(["not a run"])


def test_tables_and_sweeps_as_pandas_frames_with_their_units(tmp_path):
    """to_pandas: the same rows, each column named with its unit (the dt/4 rows of a
    checked table by default)."""
    t = sp.Table("t", ["robot", "payload", "RMS task error [m]"],
                 [["rprr", 2.0, 1.5e-5]], units=[None, "kg", "m"],
                 fine=[["rprr", 2.0, 1.4e-5]])
    df = t.to_pandas()
    assert list(df.columns) == ["robot", "payload [kg]", "RMS task error [m]"]
    assert df.iloc[0, 2] == 1.4e-5 and t.to_pandas(fine=False).iloc[0, 2] == 1.5e-5
    scenario = sp.parse_scenario({"name": "p", "base": {"robot": "rprr",
                                                        "trajectory": "linear-1",
                                                        "controller": "pd", "t_end": 0.02},
                                  "grid": {"payload": [0.0, 1.0]}})
    results = sp.run_sweep(scenario, tmp_path / "s", workers=1, figures=False)
    frame = results.to_pandas()
    assert len(frame) == 2 and "payload [kg]" in frame.columns
    assert list(frame.columns) == results.header()
    assert results._repr_html_().startswith('<div style="overflow-x: auto">')


def test_a_long_table_is_collapsed_in_html_and_whole_in_its_files(tmp_path):
    """More than COLLAPSE_ROWS rows: a <details> block that names the row count and the
    files; every row is still inside it and in the CSV."""
    from scara_pin.core.document import COLLAPSE_ROWS

    short = sp.Table("short", ["k"], [[i] for i in range(COLLAPSE_ROWS)], "ok")
    assert "<details" not in short.html()
    rows = [[i, 0.5 * i] for i in range(COLLAPSE_ROWS + 1)]
    long = sp.Table("long", ["k", "x"], rows, "many")
    h = long.html()
    assert h.startswith('<details class="long-table"><summary>Table long: '
                        f"{COLLAPSE_ROWS + 1} rows")
    assert "tables/long.csv" in h and h.count("<tr>") == COLLAPSE_ROWS + 2  # head + rows
    long.save(tmp_path)
    assert len((tmp_path / "long.csv").read_text().splitlines()) == COLLAPSE_ROWS + 2
