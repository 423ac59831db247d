"""Interleaved comparison of bench_driver configurations, the way this project judges a change.

One 20-s run of a configuration varies by up to 2x in p99 from the next, and this machine's speed
drifts within minutes (docs/BENCHMARKS.md). So each run here is a fresh set of processes, the
chosen configurations take turns, round after round, and the table gives the median and range of
every figure per configuration, with the CPU time the host stole during the runs.

    .venv/bin/python bench/interleave_driver.py [--rounds 3] [--seconds 15] NAME [NAME ...]

Each NAME must be contained in the name of exactly one configuration of bench_driver.CONFIGURATIONS,
e.g. ``"osor up's default"`` and ``"best effort"``. Real-time scheduling must be permitted, as for
bench_driver.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))

# bench_driver keeps DDS on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE) and picks a domain for the runs.
from bench_driver import CONFIGURATIONS, Configuration  # noqa: E402

#: Figures compared, as bench_driver.measure returns them, with their column headings.
FIGURES = {
    "p99": "telemetry -> publish p99 (ms)",
    "p999": "p99.9 (ms)",
    "wire_p99": "service -> wire p99 (ms)",
    "cpu": "driver CPU (% of a core)",
    "sim_cpu": "simulated hand CPU (%)",
    "stolen": "CPU time stolen (%)",
}
ONE_RUN = """
import json, sys
sys.path.insert(0, {bench!r})
import bench_driver
configuration = next(c for c in bench_driver.CONFIGURATIONS if c.name == {name!r})
result = bench_driver.measure({seconds!r}, configuration)
print("RESULT " + json.dumps({{key: result[key] for key in {keys!r}}}))
"""


def choose(names: list[str]) -> list[Configuration]:
    """The one configuration each name selects; raises SystemExit if a name selects none or several."""
    chosen = []
    for name in names:
        matches = [c for c in CONFIGURATIONS if name in c.name]
        if len(matches) != 1:
            found = "; ".join(c.name for c in matches) or "none"
            raise SystemExit(f"{name!r} must select exactly one configuration of bench_driver, found: {found}")
        chosen.append(matches[0])
    return chosen


def run_once(configuration: Configuration, seconds: float) -> dict[str, float]:
    """One measurement in a fresh interpreter, so that no run inherits another's processes or caches."""
    code = ONE_RUN.format(bench=str(BENCH), name=configuration.name, seconds=seconds, keys=list(FIGURES))
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=seconds + 180, check=False
    )
    results = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    if done.returncode != 0 or not results:
        raise RuntimeError(f"{configuration.name}: run failed (exit {done.returncode}): {done.stderr[-2000:]}")
    return json.loads(results[-1].removeprefix("RESULT "))


def cell(values: list[float]) -> str:
    return f"{statistics.median(values):.2f} ({min(values):.2f}–{max(values):.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("names", nargs="+", help="part of a configuration's name, one per configuration")
    parser.add_argument("--rounds", type=int, default=3, help="runs per configuration")
    parser.add_argument("--seconds", type=float, default=15.0, help="measurement window per run")
    args = parser.parse_args()
    chosen = choose(args.names)
    runs: dict[str, list[dict[str, float]]] = {c.name: [] for c in chosen}
    for _ in range(args.rounds):
        for configuration in chosen:
            runs[configuration.name].append(run_once(configuration, args.seconds))
    print(
        f"{args.rounds} interleaved runs of {args.seconds:.0f} s per configuration; median (range)\n\n"
        f"| configuration | {' | '.join(FIGURES.values())} |\n|---|{'---|' * len(FIGURES)}"
    )
    for name, results in runs.items():
        print(f"| {name} | " + " | ".join(cell([r[key] for r in results]) for key in FIGURES) + " |")


if __name__ == "__main__":
    main()
