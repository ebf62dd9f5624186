"""The published closed forms against Pinocchio: every known error must show up."""

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.dynamics.closed_form import ladder, published_mcg
from scara_pin.study.thesis import compare


def _causes(comparison):
    return {(e.matrix, e.index): set(e.causes) for e in comparison.disagreements()}


@pytest.mark.parametrize("model", ["rprr-text", "rprr-code", "rrpr-text"])
def test_ladder_ends_at_pinocchio(model):
    c = compare(model, n_samples=200)
    assert max(c.derived_residual.values()) < 1e-12
    assert all("unexplained" not in e.causes for e in c.entries)
    # every disagreement has a cause, and agreeing entries have none
    for e in c.entries:
        assert (e.max_abs > 1e-9) == bool(e.causes), e


def test_variant_text_errors():
    causes = _causes(compare("rprr-text", n_samples=200))
    assert "L2->L3 in p1, p2" in causes[("M", (1, 1))]
    assert "p6 in C11" in causes[("C", (1, 1))]
    assert "dtheta1 in C13" in causes[("C", (1, 3))]
    assert "COM at r" in causes[("M", (3, 3))]
    assert ("G", (2,)) not in causes  # text G uses 9.81 and the right mass


def test_variant_code_errors():
    causes = _causes(compare("rprr-code", n_samples=200))
    assert "0.5 p2 in M13" in causes[("M", (1, 3))] and "0.5 p2 in M13" in causes[("M", (3, 1))]
    assert "sign of C31" in causes[("C", (3, 1))]
    assert causes[("G", (2,))] == {"g"}
    assert "COM at r" in causes[("M", (1, 1))]


def test_standard_text_errors():
    causes = _causes(compare("rrpr-text", n_samples=200))
    assert causes[("G", (1,))] == {"G on joint 3"}
    assert causes[("G", (3,))] == {"G on joint 3"}
    assert "dtheta1 in C12" in causes[("C", (1, 2))]
    assert "r2 for r3 in p1-p3" in causes[("M", (2, 2))]


def test_code_M13_is_quarter_p2_by_hand():
    # At theta3 = 0 the code's M13 - p3 equals p2/4 with p2 = 2 (L1 L3 (m3 + m4) + L1 m3 r3).
    M, _, _ = published_mcg("rprr-code", np.zeros(4), np.zeros(4))
    p2 = 2 * (0.25 * 0.25 * 6.0 + 0.25 * 4.0 * 0.125)
    assert M[0, 2] - M[2, 2] == pytest.approx(p2 / 4)


def test_published_g_matches_appendix():
    _, _, G = published_mcg("rprr-code", np.zeros(4), np.zeros(4))
    assert G[1] == pytest.approx(9.8 * 8.0)
    names = [s.name for s in ladder("rprr-code", 9.8)]
    assert "g" not in names and "g" in [s.name for s in ladder("rprr-code", 9.81)]


def test_corrected_form_tracks_custom_parameters():
    params = sp.get_preset("table-5.1").replace(payload=0.5)
    c = compare("rprr-code", params=params, n_samples=50)
    assert max(c.derived_residual.values()) < 1e-12


def test_unknown_model_is_refused():
    with pytest.raises(sp.ScaraPinError, match="unknown published model"):
        compare("rprr-paper")


@pytest.mark.parametrize("model", ["rprr-code", "rrpr-text"])
def test_the_corrected_closed_form_plant_is_pinocchio_s_plant(model):
    """The closed-form plant at the ladder's last rung (every published error corrected)
    against Pinocchio's ABA and its derivatives at random states: ddq, d ddq/d dq and
    M^-1 to round-off, d ddq/dq (central differences of M, C dq and G) to 1e-6; the
    compiled call that writes the engine's buffers gives the same numbers."""
    from scara_pin.dynamics.plant import ClosedFormPlant, PinocchioPlant
    from scara_pin.model.params import get_preset
    from scara_pin.study.thesis import sample_states
    params = get_preset("thesis")
    robot = sp.load_robot(model.split("-")[0], params=params)
    plant = ClosedFormPlant(model, params, form=ladder(model, params.gravity)[-1].form)
    truth = PinocchioPlant(robot)
    qs, dqs = sample_states(robot, 20, seed=3)
    rng = np.random.default_rng(4)
    for q, dq in zip(qs, dqs, strict=True):
        tau = rng.uniform(-20, 20, 4)
        ddq, A, B, Mi = plant.aba_derivatives(q, dq, tau)
        ddq_t, A_t, B_t, Mi_t = truth.aba_derivatives(q, dq, tau)
        np.testing.assert_allclose(ddq, ddq_t, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(plant.aba(q, dq, tau), ddq_t, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(B, B_t, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(Mi, Mi_t, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(A, A_t, rtol=1e-6, atol=1e-6 * np.abs(A_t).max())
        bufs = [np.zeros(16), np.zeros(16), np.zeros(16), np.zeros(4)]
        plant.aba_derivatives_into(q, dq, tau, *bufs)
        for got, want in zip(bufs, (A, B, Mi, ddq), strict=True):
            np.testing.assert_array_equal(got, np.ravel(want))
        out = np.zeros(4)
        plant.aba_into(q, dq, tau, out)
        np.testing.assert_array_equal(out, plant.aba(q, dq, tau))
