"""The recorder node's parameters (README: "Parameters"); pure, so that ``osor up`` checks a
configuration before anything starts."""

from __future__ import annotations

from osor_config.parameters import ParameterSpec
from osor_msgs_py.names import TOPIC_TYPES

from .writer import COMPRESSION

RECORDER_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("path", "", "MCAP file to write (required)"),
    ParameterSpec("topics", tuple(TOPIC_TYPES), "topics to record, relative to the graph's namespace (default: all)"),
    ParameterSpec("compression", "zstd", f"chunk compression: {', '.join(COMPRESSION)}"),
)
