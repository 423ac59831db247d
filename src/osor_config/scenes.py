"""Scenes: what a session of the hand uses, so that nothing else is computed, sent or published.

A scene is ``<config>/scenes/<name>.yaml``::

    description: two-finger pinch between thumb and index   # required, one line
    joints: [index_proximal, index_distal, thumb_proximal, thumb_distal]   # or "all" (the default)
    gesture: pinch_tissue     # optional: the gesture or sequence the scene is for
    driver: {imu_rate_hz: 0}  # optional, also gestures, recorder, demo: that node's ros__parameters
                              # over nodes.yaml's (recorder: {topics: [...]} records what the scene asks)
    sim: {seed: 3}            # optional: sim.yaml's keys, over sim.yaml's (nested mappings merge)

The joints not listed are inactive: their chambers are held vented (the driver's limits for them
are 0 kPa) and the IMUs that only they need are absent, never sampled by the simulated hand nor
fused or published by the driver. An active joint needs its parent and child IMU (the topology of
``osor_msgs_py.layout``). Everything else a scene sets is checked where it is used, as the files it
overrides are.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from osor_msgs_py.layout import IMU_NAMES, JOINT_CHILD_IMU, JOINT_NAMES, JOINT_PARENT_IMU
from osor_msgs_py.names import DEMO_NODE, DRIVER_NODE, GESTURES_NODE, RECORDER_NODE

from .loader import ConfigError, ConfigNode, config_dir, merged, read_config
from .parameters import closest

SCENES_FOLDER = "scenes"
#: The nodes whose parameters a scene may set (the sections of nodes.yaml).
NODE_SECTIONS = (DRIVER_NODE, GESTURES_NODE, RECORDER_NODE, DEMO_NODE)
DEFAULT_SCENE = "full"


@dataclass(frozen=True)
class Scene:
    name: str
    description: str
    active_joints: tuple[int, ...]  # contract order
    gesture: str | None
    nodes: Mapping[str, Mapping[str, Any]]  # ros__parameters overrides, by node name
    sim: Mapping[str, Any]  # sim.yaml overrides

    @property
    def absent_imus(self) -> tuple[str, ...]:
        """The IMUs no active joint needs, in contract order."""
        needed = {int(JOINT_PARENT_IMU[j]) for j in self.active_joints} | {
            int(JOINT_CHILD_IMU[j]) for j in self.active_joints
        }
        return tuple(name for index, name in enumerate(IMU_NAMES) if index not in needed)

    @property
    def sim_overrides(self) -> dict[str, Any]:
        """What the scene changes in sim.yaml: its absent IMUs, then its own ``sim`` keys."""
        return merged({"imu": {"absent_imus": list(self.absent_imus)}}, self.sim)

    @property
    def changes_parameters(self) -> bool:
        """Whether any node's parameters differ under this scene."""
        return bool(self.inactive_joints or self.absent_imus or self.nodes)

    @property
    def inactive_joints(self) -> tuple[int, ...]:
        return tuple(j for j in range(len(JOINT_NAMES)) if j not in self.active_joints)


def scene_names(directory: Path | None = None) -> list[str]:
    """The scenes of the configuration folder, sorted (``full`` is there even without a file)."""
    return sorted({path.stem for path in _folder(directory).glob("*.yaml")} | {DEFAULT_SCENE})


def _folder(directory: Path | None) -> Path:
    return Path(directory or config_dir()) / SCENES_FOLDER


def load_scene(name: str, directory: Path | None = None) -> Scene:
    """The scene ``name``; ConfigError naming the file and key for anything invalid."""
    path = _folder(directory) / f"{name}.yaml"
    if name == DEFAULT_SCENE and not path.exists():  # a configuration folder from before scenes
        return Scene(DEFAULT_SCENE, "the whole hand, as configured", tuple(range(len(JOINT_NAMES))), None, {}, {})
    names = scene_names(directory)
    if name not in names:
        raise ConfigError(f"unknown scene {name!r}; {closest(name, names)}")
    config = read_config(path)
    description = config.string("description").strip()
    if not description:
        raise config.error("description", "must not be empty")
    scene = Scene(
        name=name,
        description=description,
        active_joints=_joints(config),
        gesture=config.string("gesture") if "gesture" in config else None,
        nodes={node: _mapping(config, node) for node in NODE_SECTIONS if node in config},
        sim=_mapping(config, "sim"),
    )
    config.check_unknown_keys()
    return scene


def _joints(config: ConfigNode) -> tuple[int, ...]:
    if "joints" not in config:
        return tuple(range(len(JOINT_NAMES)))
    joints = config.raw("joints")
    if joints == "all":
        return tuple(range(len(JOINT_NAMES)))
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise config.error("joints", f'expected "all" or a list of joint names, got {joints!r}')
    for joint in joints:
        if joint not in JOINT_NAMES:
            raise config.error("joints", f"unknown joint {joint!r}; {closest(joint, JOINT_NAMES)}")
    if len(set(joints)) != len(joints):
        raise config.error("joints", "a joint is listed twice")
    return tuple(sorted(JOINT_NAMES.index(j) for j in joints))


def _mapping(config: ConfigNode, key: str) -> Mapping[str, Any]:
    if key not in config:
        return {}
    value = config.raw(key)
    if not isinstance(value, dict):
        raise config.error(key, f"expected a mapping, got {value!r}")
    return value
