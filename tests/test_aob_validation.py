"""The configured hand model against the validation targets V1-V18 (aob_model.md section 12.1)."""

import numpy as np
import pytest

from osor_actuator.blocked import finger_blocked_force
from osor_actuator.hand import DISTAL, PROXIMAL
from osor_actuator.hysteresis import PlayHysteresis
from osor_actuator.model_config import load_hand_model, load_hysteresis
from osor_msgs_py.layout import FINGERS, joint_index

from .aob_sets import BASE_D, BASE_S, bank

DEG = np.pi / 180


@pytest.fixture(scope="module")
def hand():
    return load_hand_model()


def _change_deg(hand, pressure):
    return (hand.equilibrium(pressure).angle_rad - hand.rest_angle_rad) / DEG


def _finger_pressures(p_prox, p_dist, palm=0.0):
    p = np.full(12, palm)
    p[PROXIMAL], p[DISTAL] = p_prox, p_dist
    return p


def _finger(change, name):
    return change[joint_index(f"{name}_proximal")] + change[joint_index(f"{name}_distal")]


def test_v1_aob_s_at_100_kpa():
    assert bank(BASE_S).solve(np.array([100e3])).beta_rad[0] / DEG == pytest.approx(50, rel=0.15)


@pytest.mark.parametrize(
    ("p_prox", "p_dist", "paper", "model"), [(100, 0, 17, 17.5), (0, 100, 71, 71.4), (100, 100, 85, 85.0)]
)
def test_v2_v4_aob_h_tip_angles(hand, p_prox, p_dist, paper, model):
    tip = _finger(_change_deg(hand, _finger_pressures(p_prox * 1e3, p_dist * 1e3)), "index")
    assert tip == pytest.approx(paper, rel=0.15)
    assert tip == pytest.approx(model, abs=0.05)


def test_v5_v6_chamber_coupling_ratios(hand):
    proximal_only = _change_deg(hand, _finger_pressures(100e3, 0.0))
    distal_only = _change_deg(hand, _finger_pressures(0.0, 100e3))
    ccr_p = proximal_only[joint_index("index_distal")] / _finger(proximal_only, "index")
    ccr_d = distal_only[joint_index("index_proximal")] / _finger(distal_only, "index")
    assert ccr_p == pytest.approx(0.0211, abs=0.01)
    assert ccr_d == pytest.approx(0.3466, rel=0.15)


def test_v7_v11_finger_ranges(hand):
    high = _change_deg(hand, _finger_pressures(140e3, 140e3))
    low = _change_deg(hand, _finger_pressures(-50e3, -50e3))
    rest = {
        f: (hand.rest_angle_rad[joint_index(f"{f}_proximal")] + hand.rest_angle_rad[joint_index(f"{f}_distal")]) / DEG
        for f in FINGERS
    }
    assert _finger(high, "middle") == pytest.approx(97, rel=0.15)  # V7
    assert _finger(low, "middle") == pytest.approx(-70, rel=0.15)  # V8
    assert _finger(high, "middle") - _finger(low, "middle") == pytest.approx(167, rel=0.10)  # V9
    assert _finger(high, "ring") - _finger(low, "ring") == pytest.approx(152, rel=0.10)  # V10
    assert rest["ring"] + _finger(low, "ring") == pytest.approx(46, rel=0.10)
    assert _finger(high, "thumb") - _finger(low, "thumb") == pytest.approx(203, rel=0.10)  # V11
    assert rest["thumb"] + _finger(low, "thumb") == pytest.approx(-15, rel=0.10)


def test_v12_v13_palm_ranges(hand):
    at = {p: _change_deg(hand, np.full(12, p * 1e3)) for p in (-50, 100, 140)}
    right, left = joint_index("right_palm"), joint_index("left_palm")
    assert at[100][right] > 25  # V12: "over 25 deg at 100 kPa"
    assert at[140][right] - at[-50][right] == pytest.approx(40, rel=0.15)
    assert at[140][left] - at[-50][left] == pytest.approx(28, rel=0.15)  # V13
    angles = {p: hand.equilibrium(np.full(12, p * 1e3)).angle_rad / DEG for p in (-50, 140)}
    assert angles[-50][left] == pytest.approx(40, abs=1.0) and angles[140][left] == pytest.approx(68, abs=1.0)
    assert angles[-50][right] == pytest.approx(-20, abs=1.0) and angles[140][right] == pytest.approx(20, abs=1.0)


def test_v14_finger_blocked_force_and_golden_protocol_values():
    from osor_actuator.hand import FingerMechanics, HandModel

    base = HandModel(
        bank(BASE_D, 5),
        bank(BASE_S, 5),
        bank(BASE_S, 2),
        finger=FingerMechanics(0.41, 0.0142, 26e-3, 28e-3),
        rest_angle_rad=np.zeros(12),
        palm_contact_lever_m=35e-3,
    )
    rest = (45 * DEG, 45 * DEG)
    at = {p: finger_blocked_force(base, 3, p * 1e3, p * 1e3, rest) for p in (140, -50, 100)}
    assert at[140].force_n == pytest.approx(5.205, abs=2e-3)
    assert at[-50].force_n == pytest.approx(-1.677, abs=2e-3)
    assert at[100].force_n == pytest.approx(3.600, abs=2e-3)
    assert at[140].beta_rad[0] / DEG == pytest.approx(-15.1, abs=0.05)
    assert at[140].beta_rad[1] / DEG == pytest.approx(26.3, abs=0.05)
    np.testing.assert_allclose(at[140].normal, (-0.9773, -0.2120), atol=1e-4)
    assert at[140].force_n - at[-50].force_n == pytest.approx(6.3, rel=0.15)


def test_v15_palm_blocked_force(hand):
    span = hand.palm_blocked_force_n(np.full(2, 140e3)) - hand.palm_blocked_force_n(np.full(2, -50e3))
    np.testing.assert_allclose(span, 15.6, atol=0.05)  # the design's model value
    np.testing.assert_allclose(span, 15.5, rtol=0.15)  # the paper: 15-16 N


def test_v18_hysteresis_loop_opens_and_closes():
    s = bank(BASE_S)
    hysteresis = load_hysteresis()
    single = PlayHysteresis(hysteresis.thresholds, hysteresis.weights, hysteresis.fade_pa, 1)
    up = np.linspace(0, 100e3, 201)
    path = np.concatenate([up, up[::-1]])
    beta = np.array([s.solve(single.update(np.array([p]))).beta_rad[0] for p in path])
    loading, unloading = beta[100], beta[-101]
    assert loading / DEG == pytest.approx(25.19, abs=0.05)
    assert unloading / DEG == pytest.approx(29.00, abs=0.05)
    assert beta[200] / DEG == pytest.approx(46.0, abs=0.1)
    assert abs(beta[-1]) < 1e-12  # the loop closes at 0 kPa
