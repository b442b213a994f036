"""The ``cli`` benchmark: how long the ``ariadne`` command takes, start-up included.

Every figure is the wall time of a fresh ``ariadne`` process (the console script beside this
Python, else ``python -m executive``), the median of several runs (one in ``quick``), as a
user waits for it:

- ``help_s``: ``ariadne --help`` (target 0.3 s, issue 17);
- ``command_startup_s``: ``ariadne mission check`` of a three-line mission, which is all
  start-up: the CLI, the plugin catalog and the behaviour registry (target 0.5 s);
- ``mission_check_4mb_s``: ``ariadne mission check`` of a valid 4 MB mission of 37,000
  behaviours (target 2 s, issue 15);
- ``hostile_yaml_max_s``: the slowest of ``mission check`` on hostile files under 1 MB
  (billion laughs, a self-referencing anchor, 500,000 nested ``[``, 1,000 nested
  mappings, a 900,000-digit integer, 200,000 aliases, bytes that are not UTF-8, a 0.9 MB
  mission with one bad field at its end), each of which must fail with exit 2 (target
  1 s, issue 15); ``hostile_yaml_slowest`` names it in the log.

The files are written to a temporary folder first; nothing is timed but the processes.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import ClassVar

import structlog

from executive.errors import AriadneError
from executive.hookspecs import hookimpl
from executive.interfaces import Benchmark

log = structlog.get_logger()

#: Size of the large valid mission in bytes.
LARGE_MISSION_BYTES = 4_000_000


def ariadne_command() -> list[str]:
    """The command that runs ``ariadne`` in this environment."""
    script = Path(sys.executable).with_name("ariadne")
    if script.exists():
        return [str(script)]
    found = shutil.which("ariadne")
    return [found] if found else [sys.executable, "-m", "executive"]


def large_mission(size_bytes: int = LARGE_MISSION_BYTES) -> str:
    """A valid mission of about ``size_bytes``: one sequence of announcements."""
    lines = ["name: large", "description: a generated mission of many steps", "tree:",
             "  type: sequence", "  name: all steps", "  children:"]
    size = sum(len(line) + 1 for line in lines)
    step = 0
    while size < size_bytes:
        for line in ("    - type: announce", f"      name: step {step}",
                     f"      message: Step {step} of the generated mission, said aloud"):
            lines.append(line)
            size += len(line) + 1
        step += 1
    return "\n".join(lines) + "\n"


def hostile_files() -> dict[str, bytes]:
    """Hostile mission files under 1 MB, by name; each must be refused."""
    laughs = ["a: &a [x, x, x, x, x, x, x, x, x]"]
    for previous, name in zip("abcdefgh", "bcdefghi", strict=True):
        laughs.append(f"{name}: &{name} [" + ", ".join([f"*{previous}"] * 9) + "]")
    wrong_at_end = large_mission(900_000) + "    - type: announce\n      rounds: -1\n"
    return {
        "billion_laughs": ("\n".join(laughs) + "\n").encode(),
        "self_anchor": b"name: x\ntree: &t {type: sequence, children: [*t]}\n",
        "deep_flow": b"[" * 500_000 + b"]" * 500_000,
        "deep_block": "".join(" " * k + "a:\n" for k in range(1000)).encode(),
        "long_integer": b"name: x\nrounds: " + b"9" * 900_000 + b"\n",
        "many_aliases": b"a: &a 1\nb: [" + b",".join([b"*a"] * 200_000) + b"]\n",
        "not_utf8": b"name: caf\xe9\ntree: {type: announce, message: hi}\n",
        "bad_field_at_end": wrong_at_end.encode(),
    }


def _run(command: list[str], *, expect: int) -> float:
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - start
    if done.returncode != expect:
        raise AriadneError(f"{' '.join(command[-3:])} exited {done.returncode}, not {expect}: "
                           f"{(done.stderr or done.stdout).strip()[:300]}")
    return elapsed


def _median(command: list[str], repeats: int, *, expect: int = 0) -> float:
    return statistics.median(_run(command, expect=expect) for _ in range(repeats))


class CliBenchmark(Benchmark):
    """Wall time of ``ariadne --help``, a trivial and a 4 MB ``mission check``, hostile YAML."""

    name: ClassVar[str] = "cli"

    def run(self, *, quick: bool = False) -> dict[str, float]:
        """Run each command in fresh processes and take the median."""
        repeats = 1 if quick else 3
        ariadne = ariadne_command()
        with tempfile.TemporaryDirectory(prefix="ariadne-cli-bench-") as tmp:
            folder = Path(tmp)
            tiny = folder / "tiny.yaml"
            tiny.write_text("name: tiny\ntree: {type: announce, message: hello}\n")
            large = folder / "large.yaml"
            large.write_text(large_mission())
            help_s = _median([*ariadne, "--help"], repeats)
            startup_s = _median([*ariadne, "mission", "check", str(tiny)], repeats)
            large_s = _median([*ariadne, "mission", "check", str(large)], repeats)
            hostile: dict[str, float] = {}
            for name, data in hostile_files().items():
                path = folder / f"{name}.yaml"
                path.write_bytes(data)
                hostile[name] = _median([*ariadne, "mission", "check", str(path)], repeats,
                                        expect=2)
        slowest = max(hostile, key=hostile.__getitem__)
        log.info("cli_benchmark_done", layer="tools", hostile_yaml_slowest=slowest,
                 hostile_s={k: round(v, 3) for k, v in hostile.items()})
        return {
            "help_s": round(help_s, 3),
            "command_startup_s": round(startup_s, 3),
            "mission_check_4mb_s": round(large_s, 3),
            "hostile_yaml_max_s": round(hostile[slowest], 3),
        }


@hookimpl
def register_benchmarks() -> list[type[Benchmark]]:
    """The CLI benchmark."""
    return [CliBenchmark]
