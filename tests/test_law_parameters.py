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
