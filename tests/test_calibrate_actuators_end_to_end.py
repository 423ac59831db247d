"""``osor calibrate --actuators`` against ``osor up`` as subprocesses: the refusal while another node
commands the hand, a live sweep, and the same fit from the sweep's recording (real time)."""

from __future__ import annotations

import os
import re
import signal
import time

import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from osor_actuator import load_hand_model, load_hysteresis
from osor_actuator.calibration import load_actuator_calibration
from osor_actuator.fit import predicted_angles
from osor_actuator.sweep import ActuatorSweep
from osor_cli.configuration import export_configuration
from osor_msgs_py.names import PRESSURE_COMMAND_TOPIC
from osor_msgs_py.qos import COMMAND_QOS

from .domains import CALIBRATION, worker_domain
from .processes import osor
from .rosutil import user_node

pytestmark = pytest.mark.realtime

SWEEP_RATE_KPA_S = "140"  # a shorter sweep than the default's (13 s instead of 33)


def test_a_live_sweep_calibrates_the_hand_and_its_recording_gives_the_same_fit(tmp_path, monkeypatch, hand_model):
    domain = worker_domain(CALIBRATION)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    recording, live, offline = tmp_path / "sweep.mcap", tmp_path / "live.yaml", tmp_path / "offline.yaml"
    # The simulated hand at 200 Hz: the sweep's samples are 50 Hz, and a simulator that keeps up
    # on a busy machine measures every IMU throughout.
    config = tmp_path / "config"
    export_configuration(config, overwrite=False)
    sim = config / "sim.yaml"
    sim.write_text(sim.read_text().replace("telemetry_rate_hz: 1000", "telemetry_rate_hz: 200"))
    graph = osor(
        "--config-dir", str(config), "up", "--nodes", "driver,recorder", "--record", str(recording),
        "--duration", "120", domain=domain,
    )  # fmt: skip
    try:
        with user_node("another_commander") as (_, node):
            node.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
            refused = osor("calibrate", "--actuators", "--output", str(live), domain=domain)
            output, _ = refused.communicate(timeout=60)
        assert refused.returncode == 1, output
        assert "/osor/another_commander also command the hand" in output, output
        assert not live.exists()
        # A refusal can come a few periods into its sweep, when discovery finds the other
        # commander late; the recording tells that cut-short sweep from the next one only by a
        # pause longer than a hold and a rest (last_sweep_span), so the next one starts after it.
        default = ActuatorSweep()
        time.sleep(default.hold_s + default.rest_s)

        plot = tmp_path / "fit.png"
        sweep = osor(
            "calibrate", "--actuators", "--rate", SWEEP_RATE_KPA_S, "--output", str(live), "--plot", str(plot),
            domain=domain,
        )  # fmt: skip
        output, _ = sweep.communicate(timeout=120)
        assert sweep.returncode == 0, output
        assert plot.stat().st_size > 10_000
    finally:
        os.killpg(graph.pid, signal.SIGINT)
        graph_output, _ = graph.communicate(timeout=30)
    assert graph.returncode == 0, graph_output
    fitted = load_actuator_calibration(live)
    assert np.rad2deg(np.abs(fitted.rest_angle_rad - hand_model.rest_angle_rad)).max() < 5.0
    assert np.all(np.abs(fitted.stiffness_factor - 1.0) < 0.2), fitted.stiffness_factor

    again = osor("calibrate", "--actuators", str(recording), "--output", str(offline), domain=domain)
    output, _ = again.communicate(timeout=120)
    assert again.returncode == 0, output
    refitted = load_actuator_calibration(offline)
    # The recording is read over the sweep alone (not the rest and the vent around it): the samples
    # the live sweep fitted, but for the first setpoint's way through the driver (a few periods).
    live_samples, offline_samples = (int(re.search(r"\((\d+) samples\)", p.read_text())[1]) for p in (live, offline))
    assert abs(live_samples - offline_samples) <= 5, (live_samples, offline_samples)
    # The recording and the live sweep both hold every message the driver sent: the same sweep, so
    # the same hand. A palm's stiffness and closing factor trade off over its short range, so the
    # two are compared by the angles they predict along the sweep, not factor by factor.
    assert np.rad2deg(np.abs(refitted.rest_angle_rad - fitted.rest_angle_rad)).max() < 0.5
    sweep = ActuatorSweep(rate_pa_s=float(SWEEP_RATE_KPA_S) * 1e3)
    pressure_pa = sweep.pressures(np.arange(0.0, sweep.duration_s, 0.02))
    live_rad, offline_rad = (
        predicted_angles(load_hand_model(calibration=c), load_hysteresis(calibration=c), pressure_pa)
        for c in (fitted, refitted)
    )
    worst_deg = np.rad2deg(np.abs(live_rad - offline_rad)).max(axis=0)
    print("live against offline fit, worst difference per joint (deg):", worst_deg.round(2))
    assert worst_deg.max() < 1.0, worst_deg
