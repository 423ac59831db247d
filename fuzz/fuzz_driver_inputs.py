"""Coverage-guided fuzzing (atheris/libFuzzer) of the frame decoder and command validation.

    .venv/bin/pip install atheris
    .venv/bin/python fuzz/fuzz_driver_inputs.py decoder fuzz/corpus/decoder -runs=1000000
    .venv/bin/python fuzz/fuzz_driver_inputs.py commands fuzz/corpus/commands -runs=1000000

The first argument picks the target; the rest go to libFuzzer (-runs, -max_len, -timeout, ...).
A crash is any exception other than the target's documented error, or a timeout (hang).
"""

from __future__ import annotations

import sys
from pathlib import Path

import atheris

sys.path.insert(0, str(Path(__file__).resolve().parent))

# Coverage of the project's own modules guides the search; instrumenting numpy too would cost
# a quarter of a minute at every start and steer toward numpy's branches, not the decoder's.
with atheris.instrument_imports(include=["targets", "osor_protocol", "osor_driver", "osor_msgs_py"]):
    import targets

TARGETS = {"decoder": targets.decode_stream, "commands": targets.validate_command_bytes}


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in TARGETS:
        sys.exit(f"usage: {sys.argv[0]} {{{','.join(TARGETS)}}} [corpus] [libFuzzer options]")
    target = TARGETS[sys.argv[1]]
    atheris.Setup([sys.argv[0], *sys.argv[2:]], lambda data: target(bytes(data)))
    atheris.Fuzz()


if __name__ == "__main__":
    main()
