"""``osor``: one command for the OSOR graph.

osor up         start the graph (simulated hand by default) and run it
osor sim        run only the simulated hand on a pseudo-terminal
osor scenes     list the scenes, or describe one
osor replay     republish a recording with its timing
osor info       summarise an MCAP recording
osor recover    rebuild a complete, indexed MCAP file from one cut short
osor analyze    pressure-angle curves, step responses, tracking and re-estimation of a recording
osor estimate   the joint angles again, offline, from a recording's IMU topics
osor calibrate  fit the joints' hinge axes and zero offsets, or (--actuators) the actuators
osor model      pressure-angle curves of the AOB model
osor gestures   the gesture library: names, kinds, descriptions; one gesture's targets
osor config     export the default configuration to edit
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from osor_config import CONFIG_DIR_ENV, ConfigError
from osor_config.scenes import DEFAULT_SCENE, load_scene
from osor_driver.realtime import DEFAULT_REALTIME_PRIORITY
from osor_msgs_py.names import DEFAULT_NAMESPACE, check_namespace

from . import recordings, replay

NODE_CHOICES = ("driver", "gestures", "recorder", "demo")
#: ``--record`` without a path: a new name from the start time (osor_record.recording.default_path).
#: Not a string: argparse would pass a string ``const`` through ``type`` (``Path("")`` is ``.``).
NAMED_BY_START_TIME = object()


def _node_list(text: str) -> list[str]:
    nodes = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in nodes if n not in NODE_CHOICES]
    if unknown or not nodes:
        raise argparse.ArgumentTypeError(f"nodes must be a comma list of {', '.join(NODE_CHOICES)}; got {text!r}")
    return nodes


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _priority(text: str) -> int:
    value = int(text)
    if not 0 <= value <= 99:
        raise argparse.ArgumentTypeError(f"must be 0 (normal scheduling) or a SCHED_FIFO priority 1-99, got {text}")
    return value


def _cpu_list(text: str) -> frozenset[int]:
    try:
        cpus = frozenset(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a comma list of CPU numbers, got {text!r}") from None
    if not cpus or min(cpus) < 0:
        raise argparse.ArgumentTypeError(f"must be a comma list of CPU numbers, got {text!r}")
    return cpus


def _namespace(text: str) -> str:
    try:
        return check_namespace(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="osor", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--config-dir",
        type=Path,
        help=f"configuration folder (default: ${CONFIG_DIR_ENV} if set, else the configuration that ships with "
        "the package; 'osor config export DIR' writes a copy to edit)",
    )
    commands = parser.add_subparsers(dest="command", required=True)

    up = commands.add_parser("up", help="start the graph and run it until Ctrl-C, --duration or the end of --demo")
    up.add_argument("--port", help="pyserial URL of a real controller; default: start the simulated hand")
    up.add_argument(
        "--nodes",
        type=_node_list,
        help=f"comma list of nodes to run here: {','.join(NODE_CHOICES)} "
        "(default: driver,gestures, plus recorder with --record and demo with --demo)",
    )
    up.add_argument("--demo", action="store_true", help="count 0-9 with the number gestures, relax, then exit")
    up.add_argument("--duration", type=_positive, metavar="SECONDS", help="exit after this many seconds")
    up.add_argument(
        "--record",
        type=Path,
        nargs="?",
        const=NAMED_BY_START_TIME,
        metavar="PATH",
        help="record the graph's topics to this MCAP file (without PATH: recordings/osor_<start time>.mcap)",
    )
    up.add_argument("--overwrite", action="store_true", help="with --record: replace the file if it exists")
    up.add_argument("--params", type=Path, help="ros__parameters YAML (default: <config>/nodes.yaml)")
    up.add_argument("--sim-link", type=Path, help="also expose the simulated hand's pty at this symlink")
    up.add_argument(
        "--executor",
        choices=("events", "single"),
        default="events",
        help="events: rclpy's experimental EventsExecutor, the cheapest measured (default); "
        "single: the SingleThreadedExecutor",
    )
    up.add_argument(
        "--realtime-priority",
        type=_priority,
        default=DEFAULT_REALTIME_PRIORITY,
        metavar="N",
        help=f"run the driver's process SCHED_FIFO at this priority where permitted; 0: normal scheduling "
        f"(default {DEFAULT_REALTIME_PRIORITY})",
    )
    up.add_argument(
        "--driver-cpus",
        type=_cpu_list,
        default=frozenset(),
        metavar="LIST",
        help="run the driver alone on these CPUs (e.g. 1) and everything else, the simulated hand included, "
        "on the others",
    )
    up.add_argument(
        "--namespace",
        type=_namespace,
        default=DEFAULT_NAMESPACE,
        help=f"run every node, topic and service under this namespace, one per hand (default {DEFAULT_NAMESPACE})",
    )
    up.add_argument(
        "--scene",
        default=DEFAULT_SCENE,
        help=f"what the session uses: active joints, IMUs, rates (osor scenes lists them; default {DEFAULT_SCENE})",
    )
    up.add_argument("--parent-pid", type=int, help=argparse.SUPPRESS)  # the driver's own process: stop with it

    sim = commands.add_parser("sim", help="run the simulated hand on a pseudo-terminal until Ctrl-C")
    sim.add_argument("--link", type=Path, help="create a stable symlink to the pty at this path")
    sim.add_argument("--seed", type=int, help="override the seed of config/sim.yaml")
    sim.add_argument("--scene", default=DEFAULT_SCENE, help=f"the scene's hand (default {DEFAULT_SCENE})")

    scenes = commands.add_parser("scenes", help="list the scenes, or describe one")
    scenes.add_argument("name", nargs="?", help="the scene to describe")

    recordings.add_commands(commands, _namespace)
    replay.add_command(commands)

    config = commands.add_parser("config", help="export the default configuration to a folder, to edit")
    config_commands = config.add_subparsers(dest="config_command", required=True)
    export = config_commands.add_parser("export", help="copy the default configuration files into DIR")
    export.add_argument("folder", type=Path, metavar="DIR")
    export.add_argument("--force", action="store_true", help="overwrite files that exist")

    calibration = commands.add_parser(
        "calibrate",
        help="fit hinge axes and zero offsets to a recorded motion; --actuators: the actuators to a pressure sweep",
    )
    calibration.add_argument(
        "recording",
        type=Path,
        nargs="?",
        help="MCAP file with the /osor/imu/* topics; with --actuators, a recorded sweep (default: sweep now)",
    )
    calibration.add_argument("--output", type=Path, required=True, help="YAML file for the fitted parameters")
    calibration.add_argument(
        "--actuators",
        action="store_true",
        help="sweep the running graph's chambers (osor up --nodes driver) and fit each joint's actuator",
    )
    calibration.add_argument("--plot", type=Path, metavar="PNG", help="with --actuators: measured and fitted curves")
    calibration.add_argument(
        "--rate",
        type=_positive,
        default=30.0,
        metavar="KPA_PER_S",
        help="with --actuators: how fast the sweep ramps each chamber (default 30)",
    )
    calibration.add_argument(
        "--rest-seconds", type=_positive, default=2.0, help="the hand rests vented this long at the start (default 2)"
    )
    calibration.add_argument(
        "--namespace", type=_namespace, default=DEFAULT_NAMESPACE, help="the graph's namespace (recorded or running)"
    )

    gestures = commands.add_parser(
        "gestures", help="list the gesture library (names, kinds, descriptions), or describe one gesture or sequence"
    )
    shown = gestures.add_mutually_exclusive_group()
    shown.add_argument("name", nargs="?", help="a gesture (targets, planned pressures) or a sequence (its steps)")
    shown.add_argument("--json", action="store_true", help="print every gesture's targets and sequence's steps as JSON")
    shown.add_argument("--gallery", type=Path, metavar="PNG", help="draw every gesture's pose into a PNG")

    model = commands.add_parser("model", help="pressure-angle curves and inverse values of the AOB model")
    model.add_argument("--joint", help="pressurise only this joint's chamber (default: all chambers together)")
    model.add_argument(
        "--pressures",
        default="-50:140:10",
        metavar="LOW:HIGH:STEP",
        help="kPa; write --pressures=-50:140:10 when LOW is negative (default -50:140:10)",
    )
    model.add_argument("--angles", metavar="DEG,...", help="with --joint: pressures that hold these angles")
    model.add_argument("--json", action="store_true", help="print JSON instead of a table")
    model.add_argument("--plot", type=Path, metavar="PNG", help="plot the curves of the paper's Fig. 7(d)/(e), 8(b)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    # Keep DDS on this machine unless the user chose otherwise.
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.config_dir is not None:
        os.environ[CONFIG_DIR_ENV] = str(args.config_dir.resolve())
    try:
        if args.command == "sim":
            from .sim import run_sim

            return run_sim(args.link, args.seed, args.scene)
        if args.command == "scenes":
            from .scenes import run_scenes

            return run_scenes(args.name)
        if args.command == "model":
            from .model import run_model

            return run_model(args.joint, args.pressures, args.angles, args.json, args.plot)
        if args.command == "gestures":
            from .gestures import run_gestures

            return run_gestures(args.json, args.gallery, args.name)
        if args.command == "calibrate":
            from .calibrate import run_calibrate, run_calibrate_actuators

            if args.actuators:
                return run_calibrate_actuators(args.recording, args.output, args.plot, args.rate, args.namespace)
            if args.recording is None:
                print("osor calibrate: a recording is needed (or --actuators to sweep the hand)", file=sys.stderr)
                return 2
            return run_calibrate(args.recording, args.output, args.rest_seconds, args.namespace)
        if args.command == "config":
            from .configuration import export_configuration

            written = export_configuration(args.folder, args.force)
            print(f"wrote {len(written)} files to {args.folder}; use them with: osor --config-dir {args.folder} ...")
            return 0
        if args.command in ("info", "recover", "analyze", "estimate"):
            return recordings.run(args)
        if args.command == "replay":
            return replay.run_replay(args)
        from .configuration import new_recording_path
        from .up import UpOptions, run_up

        nodes = args.nodes or ["driver", "gestures"] + (["recorder"] if args.record is not None else []) + (
            ["demo"] if args.demo else []
        )
        if "recorder" in nodes and args.record is None:
            print("osor up: the recorder needs --record [PATH]", file=sys.stderr)
            return 2
        record = new_recording_path() if args.record is NAMED_BY_START_TIME else args.record
        with tempfile.TemporaryDirectory(prefix="osor-scene-") as folder:
            params, scene = args.params, load_scene(args.scene)
            if args.parent_pid is None and scene.changes_parameters:  # the driver's own process gets them applied
                from .scenes import scene_params_file

                params = scene_params_file(scene, args.params, Path(folder))
            options = UpOptions(
                nodes,
                args.port,
                args.demo,
                args.duration,
                record,
                params,
                args.sim_link,
                args.executor,
                args.realtime_priority,
                args.parent_pid,
                args.driver_cpus,
                args.namespace,
                args.overwrite,
                args.scene,
            )
            return run_up(options)
    except ConfigError as error:
        print(f"osor: configuration error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
