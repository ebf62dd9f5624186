"""The study's published figures (scara_pin.study.published) against a second copy: the rows
of Tables 5.4-5.16 as the thesis prints them (tests/data/published_tables.md), parsed."""

import re
from pathlib import Path

import pytest

from scara_pin.study import published

ROWS = Path(__file__).parent / "data" / "published_tables.md"
NAMES = {"PD": "pd", "PD-SMC": "pd-smc", "A-PD-SMC": "apd-smc"}


def number(cell: str) -> float:
    """A printed cell as a number: "0.0194", "$-1.36 \\times 10^{-4}$", and the garbled
    "$-3.822 \\times 10^{-}$ <br> 4" and "$-1.63 \\times$ <br> $10-4$" (exponent -4)."""
    text = re.sub(r"<br>|\$|\s|\{|\}", "", cell)
    m = re.fullmatch(r"(-?[0-9.]+)(?:\\times10\^?(-?)([0-9]+)?(?:(-)?([0-9]+))?)?", text)
    if m is None:
        raise ValueError(f"unreadable cell {cell!r}")
    mantissa, sign1, exp1, sign2, exp2 = m.groups()
    if m.group(0) == mantissa:
        return float(mantissa)
    exponent = exp1 or exp2
    sign = "-" if (sign1 or sign2) else ""
    if text.endswith("10-4") or text.endswith("10^-4"):
        sign, exponent = "-", "4"
    return float(mantissa) * 10.0 ** float(sign + exponent)


def printed() -> dict[str, dict[str, list[float]]]:
    """{table number: {controller: the row's numbers}} from the copy of the print."""
    tables, rows = {}, {}
    for line in ROWS.read_text().splitlines():
        if line.startswith("Table "):
            tables[line.split()[1]] = rows
            rows = {}
        elif line.startswith("| "):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) >= 5:
                rows[NAMES[cells[0]]] = [number(c) for c in cells[1:]]
    return tables


def test_every_figure_typed_twice_is_equal():
    copy = printed()
    for traj in published.TRAJECTORIES:
        joint_t, torque_t, task_t = published.TABLE_NUMBERS[traj]
        for c in published.CONTROLLERS:
            flat = [v for pair in published.JOINT_ERRORS[traj][c] for v in pair]
            assert flat == pytest.approx(copy[joint_t][c], rel=1e-12), (joint_t, c)
            assert list(published.TORQUES[traj][c]) == pytest.approx(copy[torque_t][c],
                                                                     rel=1e-12), (torque_t, c)
            flat = [v for pair in published.TASK_ERRORS[traj][c] for v in pair]
            assert flat == pytest.approx(copy[task_t][c], rel=1e-12), (task_t, c)


def test_the_counts_per_table_are_right():
    figs = published.figures()
    per_table: dict[str, int] = {}
    for f in figs:
        per_table[f.table] = per_table.get(f.table, 0) + 1
    # 3 controllers x 8 joint figures, x 4 torques, x 6 task figures
    expected = {t: n for traj in published.TRAJECTORIES
                for t, n in zip(published.TABLE_NUMBERS[traj], (24, 12, 18), strict=True)}
    assert per_table == expected and len(figs) == 216
    # the count: 141 nonzero joint-error and torque figures
    assert sum(1 for f in figs if f.kind != "task error" and f.value != 0) == 141
    assert len(printed()) == 12


def test_the_garbled_cells_read_as_named():
    assert number("$-3.822 \\times 10^{-}$ <br> 4") == pytest.approx(-3.822e-4)
    assert number("$-1.63 \\times$ <br> $10-4$") == pytest.approx(-1.63e-4)
    assert number("$1.56 \\times 10^{-}$ <br> 4") == pytest.approx(1.56e-4)
    assert number("0.0194") == 0.0194
