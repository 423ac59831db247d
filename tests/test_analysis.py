"""The analyses: on series whose answers are known in closed form, on the model's own hand, and on
a recording of the simulated hand (simulated time); the command line's outputs."""

import json
from pathlib import Path

import numpy as np
import pytest

from osor_actuator import load_hysteresis
from osor_analysis.analysis import AnalysisInputs, analyze
from osor_analysis.curves import LOADING, UNLOADING, directions, effective_pressures, joint_curves
from osor_analysis.recorded import RecordedHand, Series, read_recorded_hand
from osor_analysis.steps import respond, step_responses
from osor_analysis.topics import topic_stats
from osor_analysis.tracking import tracking
from osor_cli.main import main
from osor_estimator import JointFrames
from osor_msgs_py.layout import CHAMBER_NAMES, JOINT_NAMES

from .recordings import record_session

SCRIPT = ((0.3, np.full(12, 80e3)), (2.3, np.full(12, -30e3)), (4.3, np.full(12, 40e3)))
INDEX_DISTAL = JOINT_NAMES.index("index_distal")


#: One worker runs this module, so its recorded session is made once, not on every worker.
pytestmark = pytest.mark.xdist_group("analysis_session")


@pytest.fixture(scope="module")
def session(tmp_path_factory, sim_settings, kinematics):
    return record_session(
        tmp_path_factory.mktemp("analysis") / "session.mcap", sim_settings, kinematics, seconds=6.3, script=SCRIPT
    )


@pytest.fixture(scope="module")
def inputs(hand_model, kinematics):
    return AnalysisInputs(hand_model, load_hysteresis(), JointFrames.from_kinematics(kinematics))


def _hand(pressure: Series, setpoint: Series, angle: Series | None = None) -> RecordedHand:
    angle = angle or Series(np.zeros(0), np.zeros((0, 12)))
    return RecordedHand(Path("synthetic"), 0, angle, np.zeros(len(angle), np.int64), pressure, setpoint, None)


def test_a_first_order_step_has_its_closed_form_rise_and_settling_times():
    tau_s, step_pa = 0.2, 100e3
    time_s = np.arange(0.0, 2.0, 0.001)
    value = step_pa * (1 - np.exp(-time_s / tau_s))
    response = respond(time_s, value, 0.0, step_pa, band=0.05 * step_pa)
    assert response.rise_time_s == pytest.approx(tau_s * np.log(9), abs=0.002)
    assert response.settling_time_s == pytest.approx(tau_s * np.log(20), abs=0.002)
    assert response.overshoot_percent == 0.0 and abs(response.final_error) < 1e-3 * step_pa
    # A second-order system's step response; its overshoot is exp(-pi zeta / sqrt(1 - zeta^2)).
    zeta, omega_n = 0.3, 20.0
    omega_d = omega_n * np.sqrt(1 - zeta**2)
    decay = np.exp(-zeta * omega_n * time_s)
    damped = step_pa * (1 - decay * (np.cos(omega_d * time_s) + zeta / np.sqrt(1 - zeta**2) * np.sin(omega_d * time_s)))
    overshoot = respond(time_s, damped, 0.0, step_pa, band=0.05 * step_pa).overshoot_percent
    assert overshoot == pytest.approx(100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2)), rel=0.01)


def test_steps_and_tracking_of_a_lagging_chamber():
    time_s = np.arange(0.0, 6.0, 0.01)
    setpoint = np.where(time_s >= 1.0, 60e3, 0.0) + np.where(time_s >= 4.0, -60e3, 0.0)
    pressure = setpoint.copy()
    pressure[(time_s >= 1.0) & (time_s < 1.3)] = 0.0  # 0.3 s late, then on target
    pressure[(time_s >= 4.0) & (time_s < 4.3)] = 60e3
    pressure += 500.0  # a steady 0.5 kPa offset
    series = Series(time_s, np.repeat(pressure[:, None], 12, axis=1))
    setpoints = Series(time_s, np.repeat(setpoint[:, None], 12, axis=1))
    hand = _hand(series, setpoints)
    steps = step_responses(hand, [0], model=_StillModel())
    assert [(s.start_s, s.before_pa, s.after_pa) for s in steps] == [(1.0, 0.0, 60e3), (4.0, 60e3, 0.0)]
    assert steps[0].pressure.rise_time_s == pytest.approx(0.0, abs=0.011)  # a jump at 0.3 s
    assert steps[0].pressure.settling_time_s == pytest.approx(0.3, abs=0.011)
    assert steps[0].pressure.final_error == pytest.approx(500.0)
    (result,) = tracking(hand, [0])
    assert result.held_rms_pa == pytest.approx(500.0) and result.held_max_abs_pa == pytest.approx(500.0)
    assert result.max_abs_pa == pytest.approx(60e3 + 500.0)  # while it lagged the venting


class _StillModel:
    """A hand that never moves: for step measures that do not need the model."""

    def equilibrium(self, pressure_pa: np.ndarray):
        return type("Solution", (), {"angle_rad": np.zeros(np.shape(pressure_pa))})()


def test_directions_ignore_noise_and_follow_real_reversals(rng):
    triangle = np.concatenate([np.linspace(0, 100e3, 200), np.linspace(100e3, 0, 200)])
    noisy = triangle + rng.normal(0.0, 300.0, triangle.size)
    direction = directions(noisy, band_pa=2e3)
    assert (direction[:195] == LOADING).all()
    assert (direction[215:] == UNLOADING).all()
    assert np.count_nonzero(np.diff(direction)) == 1  # one reversal, not one per noise wiggle


def _directions_sample_by_sample(pressure_pa: np.ndarray, band_pa: float) -> np.ndarray:
    """The definition, one sample at a time: turn once the pressure leaves the band around the
    extreme reached since the last turn."""
    out, direction, low, high = [], LOADING, np.inf, -np.inf
    for p in pressure_pa.tolist():
        if direction == LOADING:
            high = max(high, p)
            if p < high - band_pa:
                direction, low = UNLOADING, p
        else:
            low = min(low, p)
            if p > low + band_pa:
                direction, high = LOADING, p
        out.append(direction)
    return np.array(out, dtype=np.int8)


def test_directions_equal_their_definition_sample_by_sample(rng):
    walk = np.cumsum(rng.normal(0.0, 800.0, 5000))
    np.testing.assert_array_equal(directions(walk, band_pa=2e3), _directions_sample_by_sample(walk, 2e3))


def test_the_hysteresis_over_a_series_equals_its_update_row_by_row(rng):
    series = np.cumsum(rng.normal(0.0, 3e3, (3000, 12)), axis=0)
    one_by_one, whole = load_hysteresis(), load_hysteresis()
    one_by_one.reset(series[0] - 5e3)
    whole.reset(series[0] - 5e3)
    expected = np.array([one_by_one.update(row) for row in series])
    np.testing.assert_allclose(whole.series(series), expected, rtol=0, atol=1e-6)
    np.testing.assert_allclose(whole.state, one_by_one.state, rtol=0, atol=1e-6)


def test_the_models_own_hand_matches_the_model_curve_and_shows_its_hysteresis(hand_model):
    """Angles made by the model (through its hysteresis) from a loading-unloading sweep."""
    hysteresis = load_hysteresis()
    time_s = np.arange(0.0, 8.0, 0.005)
    chamber = 100e3 * np.sin(np.pi * time_s / 4.0) ** 2  # 0 -> 100 kPa -> 0, twice
    pressure = np.zeros((time_s.size, 12))
    pressure[:, INDEX_DISTAL] = chamber
    angle = hand_model.equilibrium(effective_pressures(pressure, hysteresis, list(range(12)))).angle_rad
    hand = _hand(Series(time_s, pressure), Series(time_s[:1], np.zeros((1, 12))), Series(time_s, angle))
    (curve,) = joint_curves(hand, [INDEX_DISTAL], hand_model, load_hysteresis(), list(JOINT_NAMES))
    assert curve.loading.pressure_pa.size > 15 and curve.unloading.pressure_pa.size > 15
    assert np.rad2deg(curve.model_rms_rad) < 0.3  # the same model: only the bins' averaging differs
    assert np.rad2deg(curve.hysteresis_rad) > 1.0  # the unloading branch lies above the loading one
    common, a, b = np.intersect1d(curve.loading.pressure_pa, curve.unloading.pressure_pa, return_indices=True)
    below_the_turn = common <= 80e3  # at the top both branches meet
    assert (curve.unloading.angle_rad[b] > curve.loading.angle_rad[a])[below_the_turn].all()


def test_gaps_are_found_in_the_log_times():
    times = np.arange(0, 1000) * 5_000_000
    times[500:] += 200_000_000  # a 0.2-s silence
    stats = topic_stats("/osor/joint_states", "sensor_msgs/msg/JointState", times, 0)
    assert stats.gaps == 1 and stats.longest_interval_s == pytest.approx(0.205)
    assert stats.longest_interval_at_s == pytest.approx(499 * 0.005)


def test_the_simulated_session_analyses_as_the_hand_behaved(session, inputs):
    analysis = analyze(session.path, inputs, namespace="/osor")
    assert len(analysis.steps) == 12 * len(SCRIPT)  # every chamber stepped at every scripted time
    for step in analysis.steps:
        assert step.pressure.rise_time_s > 0 and step.pressure.overshoot_percent < 10
        if step.after_pa > 0:  # pressurising settles within the hold; venting to vacuum may not
            assert abs(step.pressure.final_error) < 3e3 and np.isfinite(step.pressure.settling_time_s)
    assert all(t.held_samples > 50 for t in analysis.tracking)
    # Proximal lines are short and follow within a kPa; distal lines and palms take seconds to vacuum.
    held_rms_pa = {CHAMBER_NAMES[t.chamber]: t.held_rms_pa for t in analysis.tracking}
    assert all(rms < 1.5e3 for name, rms in held_rms_pa.items() if name.endswith("proximal"))
    assert max(held_rms_pa.values()) < 20e3
    for curve in analysis.curves:
        assert np.rad2deg(curve.model_rms_rad) < 6.0, curve.joint  # the simulated hand is the model, moving
    re = analysis.reestimation
    assert re is not None and re.frames_compared > 200
    assert np.rad2deg(re.rms_rad).max() < 2.0  # 50-Hz IMU topics against the 1-kHz estimate
    assert {t.topic for t in analysis.topics} == set(session.messages)


def test_one_joints_analysis_reads_only_what_it_needs(session, inputs):
    analysis = analyze(session.path, inputs, namespace="/osor", joints=["index_distal"], parts=("reestimate",))
    assert analysis.topics == [] and analysis.curves == [] and analysis.steps == []
    assert analysis.hand is not None and len(analysis.hand.pressure_pa) == 0  # pressures not read
    assert analysis.hand.imu.valid.sum(axis=0).nonzero()[0].size == 2  # the joint's two IMUs
    with pytest.raises(ValueError, match="unknown joint 'index'"):
        analyze(session.path, inputs, namespace="/osor", joints=["index"])


def test_the_command_line_writes_json_csv_and_plots(session, tmp_path: Path, capsys):
    out = tmp_path / "out"
    assert (
        main(["analyze", str(session.path), "--joint", "index_distal", "--json", "--csv", str(out), "--plot", str(out)])
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert data["joints"] == ["index_distal"] and len(data["steps"]) == len(SCRIPT)
    assert data["steps"][0]["pressure"]["rise_time_s"] > 0 and data["curves"][0]["loading"]
    written = {p.name for p in out.iterdir()}
    assert {"topics.csv", "curves.csv", "steps.csv", "tracking.csv", "reestimation.csv"} <= written
    assert {"curve_index_distal.png", "pressures.png", "reestimation.png"} <= written
    assert (out / "curve_index_distal.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["analyze", str(session.path), "--only", "curves,nonsense"]) == 2
    assert main(["analyze", str(tmp_path / "missing.mcap")]) == 1
    assert "missing.mcap: cannot read" in capsys.readouterr().err


def test_osor_estimate_writes_the_angles_a_recording_reader_and_the_analysis_read_back(session, tmp_path: Path, capsys):
    """The IMU topics (50 Hz here) estimated again: as joint_states in an MCAP file that rosbags
    and ``osor analyze`` read, and as a CSV table; both near the angles the driver recorded."""
    from rosbags.highlevel import AnyReader

    estimated = tmp_path / "estimated.mcap"
    assert main(["estimate", str(session.path), "-o", str(estimated)]) == 0
    assert "wrote" in capsys.readouterr().out
    with AnyReader([estimated]) as reader:
        connections = [c for c in reader.connections if c.topic == "/osor/joint_states"]
        messages = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections)]
    assert list(messages[0].name) == list(JOINT_NAMES)
    stamps_ns = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in messages])
    angles = np.array([m.position for m in messages])
    recorded = read_recorded_hand(session.path, "/osor", pressures=False)
    truth = np.array(
        [np.interp(stamps_ns, recorded.angle_stamp_ns, column) for column in recorded.angle_rad.values.T]
    ).T
    converged = (stamps_ns - stamps_ns[0]) > 1e9
    assert np.rad2deg(np.abs(angles - truth)[converged]).max() < 6.0
    assert np.sqrt(np.mean(np.rad2deg(angles - truth)[converged] ** 2)) < 2.0
    assert main(["analyze", str(estimated), "--only", "topics"]) == 0  # the analysis reads its own output

    table = tmp_path / "estimated.csv"
    assert main(["estimate", str(session.path), "-o", str(table)]) == 0
    rows = table.read_text().splitlines()
    assert rows[0].split(",")[:2] == ["stamp_ns", f"{JOINT_NAMES[0]}_rad"] and len(rows) == len(messages) + 1
    assert np.allclose([float(v) for v in rows[-1].split(",")[1:13]], angles[-1])


def test_osor_estimate_refuses_what_it_cannot_write_or_read(session, tmp_path: Path, capsys):
    assert main(["estimate", str(session.path), "-o", str(tmp_path / "angles.txt")]) == 2
    assert "must end in .mcap or .csv" in capsys.readouterr().err
    existing = tmp_path / "taken.mcap"
    existing.write_bytes(b"keep")
    assert main(["estimate", str(session.path), "-o", str(existing)]) == 1
    assert "exists" in capsys.readouterr().err and existing.read_bytes() == b"keep"
    no_imus = tmp_path / "no_imus.mcap"
    assert main(["estimate", str(session.path), "-o", str(no_imus), "--namespace", "/elsewhere"]) == 1
    assert "holds no /elsewhere/imu/* frames" in capsys.readouterr().err and not no_imus.exists()
