"""URDF generator: committed files, valid inertias, parameter flow."""

import numpy as np
import pinocchio as pin
import pytest

import scara_pin as sp
from scara_pin.core.errors import ScaraPinError
from scara_pin.model.urdf import URDF_DIR, check_inertia, inertia_tensor, urdf_string


@pytest.mark.parametrize("topology", ["rprr", "rrpr"])
def test_committed_urdf_matches_generator(topology):
    committed = (URDF_DIR / f"scara_{topology}.urdf").read_text()
    assert committed == urdf_string(topology), (
        "urdf/ is stale: regenerate with python -c 'from scara_pin.model.urdf import write_urdfs; "
        "write_urdfs()'"
    )


@pytest.mark.parametrize("topology", ["rprr", "rrpr"])
def test_yourdfpy_reads_the_urdf_and_writes_it_back_the_same(topology):
    """An independent URDF library (yourdfpy, :func:`build_urdf`) parses what the writer
    produces, for a payload and for other link lengths, and writes every element and
    attribute back the same (its FK is checked in test_kinematics)."""
    from lxml import etree

    from scara_pin.engineering.design_map import params_for
    from scara_pin.model.urdf import build_urdf

    for params in (sp.get_preset("thesis").replace(payload=2.0), params_for(0.3)):
        ours = etree.fromstring(urdf_string(topology, params).encode(),
                                etree.XMLParser(remove_blank_text=True))
        ours.remove(ours[0])  # the header comment
        theirs = build_urdf(topology, params).write_xml().getroot()
        for axis in theirs.findall("joint[@type='fixed']/axis"):  # yourdfpy's default
            axis.getparent().remove(axis)  # (1 0 0) for a joint given none
        assert etree.tostring(theirs) == etree.tostring(ours)
        assert build_urdf(topology, params).robot.name == f"scara_{topology}"


@pytest.mark.parametrize("preset", ["thesis", "table-5.1"])
def test_inertias_are_physically_valid(preset):
    for part in sp.get_preset(preset).parts:
        inertia = inertia_tensor(part, part.length)
        check_inertia(inertia)
        a, b, c = np.diag(inertia)
        assert a + b >= c and a + c >= b and b + c >= a
        assert inertia[2, 2] == part.izz


def test_triangle_violation_is_refused():
    with pytest.raises(ScaraPinError, match="triangle"):
        check_inertia(np.diag([0.001, 0.001, 0.01]))


@pytest.mark.parametrize("topology", ["rprr", "rrpr"])
def test_committed_file_loads_in_pinocchio_like_the_in_memory_model(topology):
    model = pin.buildModelFromUrdf(str(URDF_DIR / f"scara_{topology}.urdf"))
    robot = sp.load_robot(topology)
    assert model.nq == 4 and model.nv == 4
    q = np.array([0.3, 0.1, -0.4, 0.9])
    data = model.createData()
    np.testing.assert_allclose(pin.crba(model, data, q), sp.mass_matrix(robot, q), atol=1e-14)


def test_joint_kinds_and_total_mass(robot):
    expected = ("revolute", "prismatic", "revolute", "revolute") if robot.name == "rprr" \
        else ("revolute", "revolute", "prismatic", "revolute")
    assert robot.joint_kinds == expected
    total = sum(i.mass for i in robot.model.inertias)
    assert total == pytest.approx(12.0)


def test_payload_and_custom_params_change_the_model():
    base = sp.load_robot("rprr")
    loaded = sp.load_robot("rprr", payload=1.5)
    q = np.zeros(4)
    # The slider lifts slider + forearm + tool (+ payload).
    assert sp.gravity(loaded, q)[1] - sp.gravity(base, q)[1] == pytest.approx(1.5 * 9.81)
    heavy = sp.get_preset("thesis").scaled(mass={"forearm": 2.0})
    assert sp.gravity(sp.load_robot("rprr", params=heavy), q)[1] == pytest.approx(12 * 9.81)


def test_bad_parameters_are_refused():
    with pytest.raises(ScaraPinError, match="mass"):
        sp.get_preset("thesis").scaled(mass={"arm": -1.0})
    with pytest.raises(ScaraPinError, match="unknown part"):
        sp.get_preset("thesis").scaled(mass={"elbow": 2.0})
    with pytest.raises(ScaraPinError, match="unknown preset"):
        sp.get_preset("table-9")
