"""A law's own parameters: declared once (name, units by joint kind, default rule), packed
after the gains at offsets derived from the declaration, carried by Gains and its files
(format 4; a format-3 file reads as before), scaled and refused like the six gains."""

import json

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.control import PARAMETER_NAMES
from scara_pin.control.gains import GAIN_NAMES
from scara_pin.control.law import (
    PACKED,
    PACKED_PER_JOINT,
    SIGMA,
    ControllerLaw,
    Parameter,
    law,
    pack_gains,
    parameter_offsets,
)
from scara_pin.core.errors import ScaraPinError

G4 = sp.Gains(kp=[1.0, 2.0, 3.0, 4.0], kd=[0.5] * 4, ks=[0.0] * 4, lam=[1.0] * 4, phi=0.2,
              sigma=[7.0, 8.0, 9.0, 10.0], name="hand")


def test_the_offsets_follow_the_declaration():
    g = pack_gains(G4)
    n = 4
    assert len(g) == PACKED_PER_JOINT * n == len(PACKED) * n
    np.testing.assert_array_equal(g[SIGMA * n:(SIGMA + 1) * n], [7.0, 8.0, 9.0, 10.0])
    params = (Parameter("a", ("1", "1"), lambda g: g.kp), Parameter("b", ("1", "1"),
                                                                   lambda g: g.kd))
    assert parameter_offsets(params) == (PACKED_PER_JOINT, PACKED_PER_JOINT + 1)


def test_extra_parameters_round_trip_through_dicts_and_files(tmp_path):
    g = G4.with_extra({"ki": [1.0, 2.0, 3.0, 4.0]})
    assert g.extra_names == ("ki",) and g != G4
    np.testing.assert_array_equal(g.extra_value("ki"), [1.0, 2.0, 3.0, 4.0])
    assert sp.Gains.from_dict(json.loads(json.dumps(g.as_dict()))) == g
    path = g.save(tmp_path / "g.json")
    assert json.loads(path.read_text())["scara_pin_gains"] == 4
    assert sp.Gains.load(path) == g
    # a format-3 file (no 'extra') reads as before
    old = {k: v for k, v in json.loads(G4.to_json()).items() if k != "extra"}
    old["scara_pin_gains"] = 3
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert sp.Gains.load(tmp_path / "old.json") == G4
    scaled = g.scaled({"ki": 2.0, "kp": 3.0})
    np.testing.assert_array_equal(scaled.extra_value("ki"), [2.0, 4.0, 6.0, 8.0])
    np.testing.assert_array_equal(scaled.kp, [3.0, 6.0, 9.0, 12.0])


@pytest.mark.parametrize("extra, needle", [
    ({"kp": [1.0] * 4}, "is one of the six gains"),
    ({"ki": [-1.0] * 4}, "must be >= 0"),
    ({"ki": [1.0] * 3}, "ki"),
])
def test_bad_extra_parameters_are_one_line(extra, needle):
    with pytest.raises(ScaraPinError, match=needle):
        G4.with_extra(extra)


def test_a_law_refuses_a_parameter_it_does_not_take_and_fills_its_own():
    with pytest.raises(ScaraPinError, match="which pd does not take"):
        sp.simulate("rprr", "linear-1", "pd", t_end=0.01,
                    gains=sp.THESIS_GAINS.with_extra({"ki": [1.0] * 4}))
    probe = ControllerLaw("probe", "probe", "k", "u", law(lambda G, n, j, e, de, x, vd, out:
                                                         None),
                          parameters=(Parameter("q", ("1", "1"), lambda g: 2 * g.kp),))
    filled = probe.with_parameters(G4)
    np.testing.assert_array_equal(filled.extra_value("q"), 2 * G4.kp)
    np.testing.assert_array_equal(probe.packed_parameters(G4), 2 * G4.kp)


def test_every_scalable_name_is_a_gain_or_a_declared_parameter():
    declared = {p.name for c in sp.control.REGISTRY.values() for p in c.parameters}
    assert set(PARAMETER_NAMES) == set(GAIN_NAMES) | declared
    assert PARAMETER_NAMES[:len(GAIN_NAMES)] == GAIN_NAMES


def test_gains_are_a_mapping_of_every_parameter_to_its_values():
    """g[name] is the field or the extra parameter; the names run over the six gains,
    then the extra ones; an unknown name is a KeyError naming what the gains give."""
    g = G4.with_extra({"ki": [1.0, 2.0, 3.0, 4.0]})
    assert list(g) == [*GAIN_NAMES, "ki"] and len(g) == 7
    np.testing.assert_array_equal(g["kp"], [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(g["phi"], [0.2] * 4)  # one number, spread per joint
    np.testing.assert_array_equal(g["ki"], [1.0, 2.0, 3.0, 4.0])
    assert "ki" in g and "i_max" not in g and g.get("i_max") is None
    with pytest.raises(KeyError, match="the gains give no 'nope'; they give kp, kd"):
        g["nope"]
    again = sp.Gains(**{k: v for k, v in g.items() if k in GAIN_NAMES}, name=g.name,
                     extra={"ki": g["ki"]})
    assert again == g


def test_reordered_gains_move_every_parameter_with_its_joint():
    g = G4.with_extra({"ki": [10.0, 20.0, 30.0, 40.0]})
    r = g.reordered([0, 2, 1, 3], name="swapped")
    np.testing.assert_array_equal(r["kp"], [1.0, 3.0, 2.0, 4.0])
    np.testing.assert_array_equal(r["sigma"], [7.0, 9.0, 8.0, 10.0])
    np.testing.assert_array_equal(r["ki"], [10.0, 30.0, 20.0, 40.0])  # the extra one too
    assert r.name == "swapped" and r.reordered([0, 2, 1, 3]).replace(name="hand") == g
    with pytest.raises(ScaraPinError, match="order must list each of the 4 joints once"):
        g.reordered([0, 1, 1, 3])


def test_a_law_reads_its_gains_and_its_own_parameters_by_name():
    """pd-smc reads kp, kd, ks, lam, phi; pid reads kp, kd and its ki, i_max (by their
    rules where not given: Kp^2 / (10 Kd) and 0.05 Kp); a parameter a law does not take
    is refused."""
    reads = sp.control.get("pd-smc").reads(G4)
    assert list(reads) == ["kp", "kd", "ks", "lam", "phi"]
    pid = sp.control.get("pid")
    assert pid.parameter_names == ("kp", "kd", "ki", "i_max")
    got = pid.reads(G4)
    np.testing.assert_allclose(got["ki"], G4.kp**2 / (10 * G4.kd), rtol=1e-15)
    np.testing.assert_allclose(got["i_max"], 0.05 * G4.kp, rtol=1e-15)
    with pytest.raises(ScaraPinError, match="which pd-smc does not take"):
        sp.control.get("pd-smc").reads(G4.with_extra({"ki": [1.0] * 4}))
