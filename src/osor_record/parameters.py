"""The recorder node's parameters (README: "Parameters"); pure, so that ``osor up`` checks a
configuration before anything starts."""

from __future__ import annotations

from osor_config.parameters import ParameterSpec
from osor_msgs_py.names import HAND_MARKERS_TOPIC

from .writer import COMPRESSION

RECORDER_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("path", "", "MCAP file to write (required; the base name of the files when splitting)"),
    ParameterSpec("overwrite", False, "replace the file if it exists (otherwise refused)"),
    ParameterSpec(
        "topics",
        ("*", "/diagnostics"),
        "topics to record: shell patterns, relative to the graph's namespace unless starting with '/'",
    ),
    ParameterSpec(
        "exclude",
        (HAND_MARKERS_TOPIC,),
        "topics not to record, patterns as for topics ('' excludes nothing; the default: the markers, drawn "
        "from joint_states)",
    ),
    ParameterSpec("compression", "zstd", f"chunk compression: {', '.join(COMPRESSION)}"),
    ParameterSpec(
        "chunk_seconds", 0.5, "a chunk is written at least this often: what a killed recorder loses (s)", 0.05, 10.0
    ),
    ParameterSpec("split_size_mb", 0.0, "start a new file past this size; 0 = never (MB)", 0.0, 1e6),
    ParameterSpec("split_duration_s", 0.0, "start a new file past this duration; 0 = never (s)", 0.0, 1e7),
    ParameterSpec("attachments", ("",), "files to carry in the recording (e.g. the configuration); '' = none"),
)
