"""``osor scenes``: list and describe the scenes; and the parameters file ``osor up --scene`` runs."""

from __future__ import annotations

from pathlib import Path

import yaml

from osor_config import config_dir, read_config
from osor_config.loader import merged
from osor_config.parameters import with_defaults
from osor_config.scenes import Scene, load_scene, scene_names
from osor_driver.parameters import DRIVER_PARAMETERS
from osor_msgs_py.layout import JOINT_NAMES
from osor_msgs_py.names import DRIVER_NODE, GESTURES_NODE


def run_scenes(name: str | None) -> int:
    """Without ``name``: every scene and its description; with it: what the scene changes."""
    if name is None:
        scenes = [load_scene(n) for n in scene_names()]
        width = max(len(s.name) for s in scenes)
        for scene in scenes:
            print(f"{scene.name:<{width}}  {scene.description}")
        return 0
    scene = load_scene(name)
    active = [JOINT_NAMES[j] for j in scene.active_joints]
    print(f"{scene.name}: {scene.description}")
    print(f"active joints: {'all' if len(active) == len(JOINT_NAMES) else ', '.join(active)}")
    if scene.inactive_joints:
        print(f"vented (0 kPa): {', '.join(JOINT_NAMES[j] for j in scene.inactive_joints)}")
    print(f"absent IMUs: {', '.join(scene.absent_imus) or 'none'}")
    if scene.gesture:
        print(f"gesture: {scene.gesture}")
    for what, values in (*scene.nodes.items(), ("sim", scene.sim)):
        if values:
            print(f"{what}: {yaml.safe_dump(dict(values), default_flow_style=True).strip()}")
    return 0


def driver_overrides(scene: Scene, base: dict) -> dict:
    """The driver's ros__parameters under ``scene``: inactive chambers limited to 0 kPa, absent IMUs,
    then the scene's own values over ``base`` (a nodes.yaml section)."""
    values = with_defaults(DRIVER_PARAMETERS, base)
    low, high = list(values["min_pressure_kpa"]), list(values["max_pressure_kpa"])
    for joint in scene.inactive_joints:
        low[joint] = high[joint] = 0.0
    derived = {"min_pressure_kpa": low, "max_pressure_kpa": high, "absent_imus": ",".join(scene.absent_imus)}
    return merged(merged(base, derived), scene.nodes.get(DRIVER_NODE, {}))


def scene_params_file(scene: Scene, params: Path | None, folder: Path) -> Path:
    """``params`` (default: the configuration's nodes.yaml) with the scene applied to each node's
    section, written into ``folder``; a configuration error then names the scene in the file name."""
    source = params or config_dir() / "nodes.yaml"
    read_config(source)  # readable, valid YAML, no key twice: a clear error if not
    sections = yaml.safe_load(source.read_text(encoding="utf-8")) or {}
    for node in {DRIVER_NODE, GESTURES_NODE, *scene.nodes}:
        key = next((k for k in sections if str(k).rsplit("/", 1)[-1] == node), node)
        values = dict((sections.get(key) or {}).get("ros__parameters", {}))
        if node == DRIVER_NODE:
            values = driver_overrides(scene, values)
        else:
            if node == GESTURES_NODE:  # the gestures leave the vented chambers alone
                values["inactive_joints"] = ",".join(JOINT_NAMES[j] for j in scene.inactive_joints)
            values = merged(values, scene.nodes.get(node, {}))
        sections[key] = {"ros__parameters": values}
    path = folder / f"{source.stem}_scene_{scene.name}.yaml"
    path.write_text(yaml.safe_dump(sections, sort_keys=False))
    return path
