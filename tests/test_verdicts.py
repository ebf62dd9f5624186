"""The report's conclusions read its tables by column name: each is checked on a small
table whose answer is known, and on the same table with the answer inverted."""

import pytest

from scara_pin.output import verdicts
from scara_pin.output.document import Table
from scara_pin.output.sections import conclusions
from scara_pin.params import ScaraPinError

TRAJS = ["linear-1", "circle-1"]
COLS = ["robot", "trajectory", "controller", "RMS task error [m]", "energy [J]",
        "peak |u| slider [N]", "peak |u| base [N m]"]


def tracking(variant_better: bool) -> Table:
    """Variant (rprr) better on 3 of 4 pairs when ``variant_better``, else on 1 of 4;
    the variant's slider and energy are always the larger."""
    rows = []
    errors = {("linear-1", "pd"): (1.0, 2.0), ("circle-1", "pd"): (1.0, 2.0),
              ("linear-1", "pd-smc"): (1.0, 2.0), ("circle-1", "pd-smc"): (3.0, 0.5)}
    for (t, c), (ev, es) in errors.items():
        if not variant_better:
            ev, es = es, ev
        rows.append(["rprr", t, c, ev * 1e-3, 10.0, 90.0, 5.0 if c == "pd" else 7.0])
        rows.append(["rrpr", t, c, es * 1e-3, 4.0, 45.0, 6.0])
    return Table("fair_tracking", COLS, rows)


def payload(variant_moves_more: bool) -> Table:
    big, small = (2e-3, 1e-3) if variant_moves_more else (1e-3, 2e-3)
    return Table("fair_payload", ["robot", "controller", "change [m]"],
                 [["rprr", "pd", big], ["rrpr", "pd", small],
                  ["rprr", "pd-smc", -big], ["rrpr", "pd-smc", -small]])


@pytest.mark.parametrize("variant_better, wins", [(True, 3), (False, 1)])
def test_the_robot_verdict_counts_the_pairs_each_way(variant_better, wins):
    v = verdicts.robot_verdict(tracking(variant_better), payload(True))
    assert v["wins"] == wins and v["total"] == 4
    assert v["better"] == ({"pd": 2, "pd-smc": 1} if variant_better else {"pd": 0, "pd-smc": 1})
    assert v["energy"] == {"rprr": 40.0, "rrpr": 16.0}
    assert v["slider"] == {"rprr": 90.0, "rrpr": 45.0}


@pytest.mark.parametrize("more, worse", [(True, ["pd", "pd-smc"]), (False, [])])
def test_the_payload_comparison_each_way(more, worse):
    v = verdicts.robot_verdict(tracking(True), payload(more))
    assert v["payload_worse"] == worse


@pytest.mark.parametrize("variant_better", [True, False])
def test_the_controller_ranking_each_way(variant_better):
    costs = verdicts.controller_costs(tracking(variant_better), "rprr")
    names = [c for c, *_ in costs]
    # variant_better: pd 1, 1 -> 1.0e-3; pd-smc 1, 3 -> 2.0e-3; inverted: pd 2.0, pd-smc 1.25
    assert names == (["pd", "pd-smc"] if variant_better else ["pd-smc", "pd"])
    assert dict((c, base) for c, _, _, base in costs) == {"pd": 5.0, "pd-smc": 7.0}


def test_best_skips_diverged_rows_and_picks_the_lowest():
    t = Table("digital", ["robot", "control rate [Hz]", "controller", "status",
                          "RMS task error [m]"],
              [["rprr", 1000.0, "pd", "ok", 2e-3], ["rprr", 1000.0, "pd-smc", "diverged", None],
               ["rprr", 1000.0, "apd-smc", "ok", 1e-3], ["rprr", 4000.0, "pd", "diverged", None]])
    b = verdicts.best(t, "RMS task error [m]", robot="rprr", status="ok",
                      **{"control rate [Hz]": 1000.0})
    assert b["controller"] == "apd-smc"
    assert verdicts.best(t, "RMS task error [m]", status="ok",
                         **{"control rate [Hz]": 4000.0}) is None


class FakeContext:
    def __init__(self, variant_better):
        self.shared = {"fair": {"tracking": tracking(variant_better), "payload": payload(True),
                                "trajs": TRAJS},
                       "digital": {"table": Table("digital", ["robot", "control rate [Hz]",
                                                              "controller", "status",
                                                              "RMS task error [m]"],
                                                  [["rprr", 1000.0, "pd", "ok", 1e-3]])}}
        self.findings = []

    def finding(self, text):
        self.findings.append(text)


@pytest.mark.parametrize("variant_better, says", [
    (True, "the variant is the better tracker (3 of 4 pairs)"),
    (False, "the standard SCARA is the better robot: it tracks better in 3 of 4 pairs")])
def test_the_conclusions_text_follows_the_table(variant_better, says):
    ctx = FakeContext(variant_better)
    sec = conclusions.build(ctx)
    text = " ".join(b.body for b in sec.blocks)
    assert says in text
    assert "rprr at 1000 Hz: pd (1.00e-03 m)" in text


def test_a_missing_column_or_row_is_named():
    t = tracking(True)
    with pytest.raises(ScaraPinError, match="no column 'RMS': .*RMS task error"):
        t.value("RMS", robot="rprr")
    with pytest.raises(ScaraPinError, match="4 rows match"):
        t.value("energy [J]", robot="rprr")
