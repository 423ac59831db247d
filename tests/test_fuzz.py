"""Fuzzing the driver's input boundaries: property-based (hypothesis) and a short coverage-guided
(atheris) run from the committed corpus. The long run is a documented command (README)."""

from __future__ import annotations

import contextlib
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from osor_protocol.errors import MessageError
from osor_protocol.frames import encode_frame
from osor_protocol.messages import Codec

FUZZ = Path(__file__).resolve().parents[1] / "fuzz"
sys.path.insert(0, str(FUZZ))
import targets  # noqa: E402

CODEC = Codec(12, 13)


@settings(max_examples=500)
@given(st.binary(max_size=3000))
def test_any_byte_stream_decodes_without_raising(data):
    targets.decode_stream(data)


@settings(max_examples=300)
@given(st.lists(st.binary(max_size=250), max_size=8))
def test_garbage_between_valid_frames_never_hides_them(garbage):
    frames = [encode_frame(0x13, seq, b"") for seq in range(len(garbage) + 1)]
    stream = frames[0] + b"".join(
        g.replace(b"\x00", b"") + b"\x00" + f for g, f in zip(garbage, frames[1:], strict=True)
    )
    # The first byte sets decode_stream's chunk size; the delimiter after it keeps it off frame 0.
    assert targets.decode_stream(b"\xff\x00" + stream) == len(frames)


@settings(max_examples=500)
@given(st.integers(0, 0xFF), st.binary(max_size=300))
def test_message_decoding_raises_only_message_errors(msg_type, payload):
    with contextlib.suppress(MessageError):
        CODEC.decode(msg_type, payload)


@settings(max_examples=500)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), max_size=20))
def test_command_validation_accepts_only_12_finite_values_and_clamps_them(values):
    data = np.array(values, dtype=np.float64).tobytes()
    accepted = targets.validate_command_bytes(data)
    assert accepted == (len(values) == 12 and bool(np.all(np.isfinite(values))))


atheris = pytest.importorskip("atheris")


@pytest.mark.parametrize("target", ["decoder", "commands"])
def test_a_short_coverage_guided_run_finds_no_crash_or_hang(target, tmp_path):
    corpus = tmp_path / target
    shutil.copytree(FUZZ / "corpus" / target, corpus)  # libFuzzer adds new inputs to its corpus
    result = subprocess.run(
        [sys.executable, str(FUZZ / "fuzz_driver_inputs.py"), target, str(corpus), "-runs=3000", "-timeout=5"],
        check=False, capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    # libFuzzer checks -runs between executions, so it can report a run or two past it.
    done = re.search(r"^Done (\d+) runs", result.stderr, re.MULTILINE)
    assert done is not None and int(done.group(1)) >= 3000, result.stderr[-2000:]
