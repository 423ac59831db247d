"""The rclpy side of recording and replay: message classes by type name, QoS profiles from specs."""

from __future__ import annotations

import importlib

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .writer import QosSpec


def message_class(type_name: str) -> type:
    """The Python class of 'pkg/msg/Type'; ImportError, AttributeError or ValueError if not installed."""
    package, interface, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{interface}"), name)


def qos_spec(profile: QoSProfile) -> QosSpec:
    """rclpy's profile in the recording's vocabulary."""
    return QosSpec(
        history=profile.history.name.lower(),
        depth=profile.depth,
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
    )


def qos_profile(spec: QosSpec) -> QoSProfile:
    """A keep-last profile from a spec."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if spec.reliability == "best_effort" else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if spec.durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )
