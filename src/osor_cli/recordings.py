"""The commands that work on recordings: ``osor info``, ``osor recover``, ``osor analyze``,
``osor estimate``.

osor info FILE                        topics, counts, rates (from the summary section)
osor recover FILE [-o OUT]            a complete, indexed copy of a file cut short
osor analyze FILE [--joint J ...]     curves, step responses, tracking, re-estimation
        [--only PARTS] [--json] [--plot DIR] [--csv DIR] [--frames FILE] [--params FILE]
osor estimate FILE -o OUT.mcap|OUT.csv   the joint angles again from the recorded IMU topics
        [--frames FILE] [--params FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from osor_msgs_py.layout import JOINT_NAMES
from osor_msgs_py.names import DEFAULT_NAMESPACE

#: Files at least this big get a progress bar while their channels are read (on a terminal).
PROGRESS_MIN_BYTES = 20_000_000


def add_commands(commands: argparse._SubParsersAction, namespace_type) -> None:
    info = commands.add_parser("info", help="summarise an MCAP recording (from its summary section)")
    info.add_argument("path", type=Path)

    recover = commands.add_parser("recover", help="rebuild a complete, indexed MCAP file from one cut short")
    recover.add_argument("path", type=Path, help="the damaged or truncated file (never written)")
    recover.add_argument("-o", "--output", type=Path, help="the rebuilt file (default: FILE_recovered.mcap)")
    recover.add_argument("--overwrite", action="store_true", help="replace the output if it exists")

    analyze = commands.add_parser("analyze", help="pressure-angle curves, step responses, tracking, re-estimation")
    analyze.add_argument("path", type=Path)
    analyze.add_argument(
        "--joint", action="append", choices=JOINT_NAMES, metavar="JOINT", help="only this joint (repeatable)"
    )
    analyze.add_argument(
        "--only", metavar="PARTS", help="comma list of: topics,curves,steps,tracking,reestimate (default all)"
    )
    analyze.add_argument("--json", action="store_true", help="print JSON instead of tables")
    analyze.add_argument("--plot", type=Path, metavar="DIR", help="write PNG figures into DIR")
    analyze.add_argument("--csv", type=Path, metavar="DIR", help="write CSV tables into DIR")
    analyze.add_argument("--frames", type=Path, help="joint frames file for re-estimation (default: kinematics.yaml)")
    analyze.add_argument(
        "--params", type=Path, help="estimator settings from this ros__parameters file (default: nodes.yaml)"
    )
    analyze.add_argument(
        "--namespace", type=namespace_type, default=DEFAULT_NAMESPACE, help="the recorded graph's namespace"
    )

    estimate = commands.add_parser("estimate", help="the joint angles again, offline, from the recorded IMU topics")
    estimate.add_argument("path", type=Path)
    estimate.add_argument(
        "-o", "--output", type=Path, required=True, help="OUT.mcap (joint_states) or OUT.csv (angles and 1 sigma)"
    )
    estimate.add_argument("--overwrite", action="store_true", help="replace the output if it exists")
    estimate.add_argument("--frames", type=Path, help="joint frames file (default: kinematics.yaml's)")
    estimate.add_argument(
        "--params", type=Path, help="estimator settings from this ros__parameters file (default: nodes.yaml)"
    )
    estimate.add_argument(
        "--namespace", type=namespace_type, default=DEFAULT_NAMESPACE, help="the recorded graph's namespace"
    )


def run(args: argparse.Namespace) -> int:
    from osor_record.scan import RecordingReadError
    from osor_record.writer import RecordingError

    command = {"info": _info, "recover": _recover, "analyze": _analyze, "estimate": _estimate}[args.command]
    try:
        return command(args)
    except (RecordingReadError, RecordingError) as error:
        print(f"osor {args.command}: {error}", file=sys.stderr)
        return 1


def _info(args: argparse.Namespace) -> int:
    from osor_record.summary import format_summary, summarize

    print(format_summary(args.path, summarize(args.path)))
    return 0


def _recover(args: argparse.Namespace) -> int:
    from osor_record.recover import recover

    output = args.output or args.path.with_name(f"{args.path.stem}_recovered.mcap")
    report = recover(args.path, output, overwrite=args.overwrite)
    if report.complete:
        print(f"{args.path} was complete; {output} holds all of its {report.messages} messages")
    else:
        lost = report.bytes_total - report.bytes_read
        print(
            f"wrote {output}: {report.messages} messages in {report.chunks} chunks, read up to byte "
            f"{report.bytes_read} of {report.bytes_total} ({lost} bytes after it lost: {report.stopped})"
        )
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from osor_analysis.analysis import ANALYSES, analyze

    parts = tuple(p.strip() for p in args.only.split(",")) if args.only else ANALYSES
    unknown = [p for p in parts if p not in ANALYSES]
    if unknown:
        print(f"osor analyze: --only {unknown[0]!r}: choose from {', '.join(ANALYSES)}", file=sys.stderr)
        return 2
    for folder in (args.plot, args.csv):
        if folder is not None and folder.exists() and not folder.is_dir():
            print(f"osor analyze: {folder} is a file, not a folder", file=sys.stderr)
            return 2
    inputs = _inputs(args.frames, args.params)
    with _progress(args.path) as progress:
        analysis = analyze(
            args.path, inputs, namespace=args.namespace, joints=args.joint, parts=parts, progress=progress
        )
    if args.json:
        from osor_analysis.report import to_json

        print(json.dumps(to_json(analysis), indent=2))
    else:
        from osor_analysis.report import to_text

        print(to_text(analysis))
    for folder, kind in ((args.csv, "csv"), (args.plot, "plot")):
        if folder is None:
            continue
        folder.mkdir(parents=True, exist_ok=True)
        if kind == "csv":
            from osor_analysis.report import write_csv

            written = write_csv(analysis, folder)
        else:
            from osor_analysis.plots import write_plots

            written = write_plots(analysis, folder)
        print(f"wrote {len(written)} files to {folder}", file=sys.stderr)
    return 0


def _estimate(args: argparse.Namespace) -> int:
    from .estimate import run_estimate

    inputs = _inputs(args.frames, args.params)
    return run_estimate(
        args.path,
        args.output,
        frames=inputs.frames,
        settings=inputs.estimator,
        initial_angle_rad=inputs.model.rest_angle_rad,
        namespace=args.namespace,
        overwrite=args.overwrite,
    )


def _inputs(frames_file: Path | None, params_file: Path | None):
    """The model, and the estimator's frames and settings, from the configuration in use."""
    from osor_actuator import load_hand_model, load_hysteresis
    from osor_analysis.analysis import AnalysisInputs
    from osor_config import config_dir
    from osor_config.parameters import read_node_parameters, with_defaults
    from osor_driver.parameters import DRIVER_PARAMETERS, settings_from_parameters
    from osor_estimator import JointFrames
    from osor_estimator.frames_file import load_joint_frames
    from osor_kinematics import load_hand_kinematics
    from osor_msgs_py.names import DRIVER_NODE

    params_file = params_file or config_dir() / "nodes.yaml"
    values = read_node_parameters(params_file, {DRIVER_NODE: DRIVER_PARAMETERS}, only=DRIVER_NODE).get(DRIVER_NODE, {})
    settings = settings_from_parameters(with_defaults(DRIVER_PARAMETERS, values))
    kinematics = load_hand_kinematics()
    if frames_file is None:
        frames = JointFrames.from_kinematics(kinematics)
    else:
        frames = load_joint_frames(frames_file, kinematics)
    return AnalysisInputs(load_hand_model(), load_hysteresis(), frames, settings.estimator)


@contextlib.contextmanager
def _progress(path: Path) -> Iterator[Callable[[int], object] | None]:
    """A tqdm bar over the bytes of chunks read, for big files on a terminal; None otherwise."""
    try:
        size = path.stat().st_size
    except OSError:
        size = 0
    if size < PROGRESS_MIN_BYTES or not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=size, unit="B", unit_scale=True, desc=f"reading {path.name}", leave=False) as bar:
        yield bar.update
