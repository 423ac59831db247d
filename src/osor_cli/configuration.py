"""The whole configuration of a graph, checked before anything starts: the parameters file (every
node section and parameter known and valid), and every configuration file the nodes to run read
(kinematics, actuators, gestures, the simulated hand, a joint-frames file). A mistake anywhere is a
ConfigError naming the file and the key, before a simulator, a driver or a node has started.

Also ``osor config export``: the packaged defaults, copied to a folder to edit.
"""

from __future__ import annotations

import datetime
import importlib.metadata
import shutil
from dataclasses import dataclass
from pathlib import Path

from osor_actuator import load_fast_path_settings, load_hand_model, load_hysteresis
from osor_config import ConfigError, config_dir
from osor_config.loader import default_config_dir
from osor_config.parameters import Value, read_node_parameters, with_defaults
from osor_config.scenes import Scene
from osor_driver.parameters import DRIVER_PARAMETERS, settings_from_parameters
from osor_estimator.frames_file import load_joint_frames
from osor_gestures.library import GestureLibrary, load_gesture_library
from osor_gestures.parameters import DEMO_PARAMETERS, GESTURE_PARAMETERS, joint_indices
from osor_gestures.planner import planning_model
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.names import DEMO_NODE, DRIVER_NODE, GESTURES_NODE, RECORDER_NODE
from osor_record.parameters import RECORDER_PARAMETERS
from osor_record.recording import check_output, default_path
from osor_record.writer import RecordingError
from osor_sim.contact import HandContact
from osor_sim.settings import load_sim_settings

NODE_PARAMETERS = {
    DRIVER_NODE: DRIVER_PARAMETERS,
    GESTURES_NODE: GESTURE_PARAMETERS,
    RECORDER_NODE: RECORDER_PARAMETERS,
    DEMO_NODE: DEMO_PARAMETERS,
}
CONFIG_FILE_SUFFIX = ".yaml"
CONFIGURATION_FILES = ("nodes.yaml", "gestures.yaml", "actuators.yaml", "kinematics.yaml", "sim.yaml")


@dataclass(frozen=True)
class GraphConfiguration:
    params_file: Path
    parameters: dict[str, dict[str, Value]]  # per node: the file's values, checked and typed
    joint_frames_file: Path | None = None
    gesture_library: GestureLibrary | None = None  # loaded (its oppositions solved) once, for the gesture node

    def overrides(self, node: str) -> dict[str, Value]:
        return dict(self.parameters.get(node, {}))

    def files_to_attach(self) -> list[str]:
        """What a recording carries: the configuration files in use and the joint frames file."""
        folder = config_dir()
        files = [self.params_file, *(folder / name for name in CONFIGURATION_FILES if name != "nodes.yaml")]
        if self.joint_frames_file is not None:
            files.append(self.joint_frames_file)
        return [str(path) for path in files if path.is_file()]


def new_recording_path() -> Path:
    """A new name from the start time in ``recordings/`` (created for it): ``--record`` without a
    path, so that running the same command twice never meets the first run's file."""
    path = default_path(datetime.datetime.now())
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def recording_metadata(namespace: str, configuration: GraphConfiguration) -> dict[str, dict[str, str]]:
    """What a recording says of the graph that made it (an MCAP metadata record)."""
    return {
        "osor_hand": {
            "software_version": importlib.metadata.version("osor-hand"),
            "namespace": namespace,
            "parameters_file": str(configuration.params_file),
            "configuration_folder": str(config_dir()),
            "joint_frames_file": str(configuration.joint_frames_file or ""),
        }
    }


def check_configuration(
    params_file: Path | None,
    nodes: list[str],
    simulated: bool,
    recording: Path | None = None,
    overwrite: bool = False,
    *,
    scene: Scene | None = None,
) -> GraphConfiguration:
    """Read and check everything ``nodes`` will read, and where the recorder will write; ConfigError
    at the first problem."""
    params_file = params_file or config_dir() / "nodes.yaml"
    parameters = read_node_parameters(params_file, NODE_PARAMETERS)
    if RECORDER_NODE in nodes and recording is not None:
        try:
            check_output(recording, overwrite)
        except RecordingError as error:
            raise ConfigError(str(error)) from None
    frames_file = library = None
    kinematics = load_hand_kinematics()
    if DRIVER_NODE in nodes:
        values = with_defaults(DRIVER_PARAMETERS, parameters.get(DRIVER_NODE, {}))
        try:
            settings_from_parameters(values)
        except ConfigError as error:
            raise ConfigError(f"{params_file}: {DRIVER_NODE}: {error}") from None
        if values["joint_frames_file"]:
            frames_file = Path(values["joint_frames_file"])
            load_joint_frames(frames_file, kinematics)
    model = load_hand_model()
    load_fast_path_settings()
    load_hysteresis()
    if GESTURES_NODE in nodes:
        library = load_gesture_library(model=model, kinematics=kinematics)
        known = {*library.names, *library.sequences}
        if scene is not None and scene.gesture is not None and scene.gesture not in known:
            raise ConfigError(f"scene {scene.name}: {scene.gesture!r} is no gesture or sequence of gestures.yaml")
        gesture_values = with_defaults(GESTURE_PARAMETERS, parameters.get(GESTURES_NODE, {}))
        try:
            joint_indices(gesture_values["inactive_joints"])
        except ConfigError as error:
            raise ConfigError(f"{params_file}: {GESTURES_NODE}: {error}") from None
        calibration_file = gesture_values["actuator_calibration_file"]
        if calibration_file:
            try:
                planning_model(Path(calibration_file))
            except ConfigError as error:
                raise ConfigError(f"{params_file}: {GESTURES_NODE}: actuator_calibration_file: {error}") from None
    if simulated:
        sim = load_sim_settings(scene=scene)
        if sim.objects:
            contact = HandContact(kinematics, sim.objects)
            contact.check_clear(model.rest_angle_rad)
    return GraphConfiguration(params_file, parameters, frames_file, library)


def export_configuration(folder: Path, overwrite: bool) -> list[Path]:
    """Copy the packaged configuration files into ``folder`` (created if missing); refuses to
    overwrite a file unless ``overwrite``. Returns the files written."""
    source = default_config_dir()
    files = sorted(p for p in source.rglob(f"*{CONFIG_FILE_SUFFIX}") if p.is_file())
    targets = [folder / p.relative_to(source) for p in files]
    existing = [t for t in targets if t.exists()]
    if existing and not overwrite:
        raise ConfigError(f"{existing[0]} exists; pass --force to overwrite the files in {folder}")
    try:
        for path, target in zip(files, targets, strict=True):
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)
    except OSError as error:
        raise ConfigError(f"cannot write the configuration to {folder}: {error.strerror} ({error.filename})") from None
    return targets
