"""One analysis of one recording: what to compute decides what is read.

``ANALYSES`` names the parts; each reads only the channels it needs: ``topics`` none (the summary
section and message indexes), ``curves``, ``steps`` and ``tracking`` the joint states, pressures and
setpoints, ``reestimate`` the joint states and the IMU topics of the joints analysed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from osor_actuator import HandModel
from osor_actuator.hysteresis import PlayHysteresis
from osor_estimator import EstimatorSettings, JointFrames
from osor_msgs_py.layout import JOINT_NAMES
from osor_msgs_py.names import IMU_TOPICS, qualified
from osor_record.channels import Progress, read_log_times
from osor_record.summary import summarize

from .curves import JointCurve, joint_curves
from .recorded import RecordedHand, read_recorded_hand
from .reestimate import Reestimation, reestimate
from .steps import StepResponse, step_responses
from .topics import TopicStats, topic_stats
from .tracking import Tracking, tracking

ANALYSES = ("topics", "curves", "steps", "tracking", "reestimate")


@dataclass(frozen=True)
class AnalysisInputs:
    """What an analysis needs besides the recording: the model, and the estimator's frames and settings."""

    model: HandModel
    hysteresis: PlayHysteresis
    frames: JointFrames
    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)


@dataclass(frozen=True)
class Analysis:
    path: Path
    joints: list[int]  # contract indices analysed
    from_summary_section: bool
    topics: list[TopicStats]
    curves: list[JointCurve]
    steps: list[StepResponse]
    tracking: list[Tracking]
    reestimation: Reestimation | None
    hand: RecordedHand | None  # the series read (None when only topics were asked for)
    messages_decoded: int
    read_seconds: float  # reading and decoding the channels used


def analyze(
    path: Path,
    inputs: AnalysisInputs,
    *,
    namespace: str,
    joints: list[str] | None = None,
    parts: tuple[str, ...] = ANALYSES,
    progress: Progress | None = None,
) -> Analysis:
    """Analyse ``path``: the ``parts`` of ANALYSES, for ``joints`` (default: all 12)."""
    unknown = [p for p in parts if p not in ANALYSES]
    if unknown:
        raise ValueError(f"unknown analysis {unknown[0]!r}; valid: {', '.join(ANALYSES)}")
    bad = [j for j in joints or [] if j not in JOINT_NAMES]
    if bad:
        raise ValueError(f"unknown joint {bad[0]!r}; valid: {', '.join(JOINT_NAMES)}")
    indices = list(range(len(JOINT_NAMES))) if not joints else [JOINT_NAMES.index(j) for j in joints]
    summary = summarize(path)
    stats: list[TopicStats] = []
    if "topics" in parts:
        times = read_log_times(path)
        start = min((int(t[0]) for t in times.values() if t.size), default=0)
        stats = [
            topic_stats(row.topic, row.type_name, times.get(row.topic, np.zeros(0, np.int64)), start) for row in summary
        ]
    hand = None
    clock = time.perf_counter()
    if any(p in parts for p in ("curves", "steps", "tracking", "reestimate")):
        hand = read_recorded_hand(
            path,
            namespace,
            pressures=any(p in parts for p in ("curves", "steps", "tracking")),
            imu_topics=_imu_topics(indices, inputs.frames, namespace) if "reestimate" in parts else (),
            progress=progress,
        )
    read_seconds = time.perf_counter() - clock
    return Analysis(
        path=path,
        joints=indices,
        from_summary_section=summary.from_summary_section,
        topics=stats,
        curves=joint_curves(hand, indices, inputs.model, inputs.hysteresis, list(JOINT_NAMES))
        if hand is not None and "curves" in parts
        else [],
        steps=step_responses(hand, indices, inputs.model) if hand is not None and "steps" in parts else [],
        tracking=tracking(hand, indices) if hand is not None and "tracking" in parts else [],
        reestimation=reestimate(hand, inputs.frames, inputs.estimator)
        if hand is not None and "reestimate" in parts
        else None,
        hand=hand,
        messages_decoded=_decoded(hand),
        read_seconds=read_seconds,
    )


def _imu_topics(joints: list[int], frames: JointFrames, namespace: str) -> tuple[str, ...]:
    """The IMU topics the joints' estimates use: each joint's parent and child IMU."""
    used = sorted({int(i) for j in joints for i in (frames.parent_imu[j], frames.child_imu[j])})
    return tuple(qualified(IMU_TOPICS[i], namespace) for i in used)


def _decoded(hand: RecordedHand | None) -> int:
    if hand is None:
        return 0
    imu = 0 if hand.imu is None else int(hand.imu.valid.sum())
    return len(hand.angle_rad) + len(hand.pressure_pa) + len(hand.setpoint_pa) + imu
