"""The command line's own behaviour: version, errors as one line, exit codes."""

from __future__ import annotations

import subprocess
import sys

from executive import __version__
from tests.conftest import ROOT, run_ariadne

#: Libraries that ``ariadne --help`` must not import (issue 17: start-up by lazy imports).
HEAVY_MODULES = ("numpy", "structlog", "pluggy", "py_trees", "yaml", "matplotlib", "numba")


def test_version() -> None:
    result = run_ariadne("--version")
    assert result.returncode == 0
    assert result.stdout.strip() == f"ariadne {__version__}"


def test_unknown_benchmark_is_one_line_and_status_2() -> None:
    result = run_ariadne("bench", "no-such-bench")
    assert result.returncode == 2
    assert result.stderr.strip().startswith("ariadne: unknown benchmark 'no-such-bench'")
    assert "Traceback" not in result.stderr


def test_missing_building_is_one_line_and_status_2(tmp_path) -> None:
    result = run_ariadne("building", "check", str(tmp_path / "nowhere"))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.stderr


def test_log_json_writes_json_lines(tmp_path) -> None:
    log = tmp_path / "log.jsonl"
    result = run_ariadne("--log-json", str(log), "--log-level", "debug", "plugins", "--json")
    assert result.returncode == 0, result.stderr
    import json

    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert any(e["event"] == "plugin_registered" and e["layer"] == "executive" for e in events)


def test_importing_the_cli_loads_no_heavy_library() -> None:
    code = (
        "import sys\n"
        "import executive.cli.main\n"
        f"print(' '.join(m for m in {HEAVY_MODULES!r} if m in sys.modules))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=ROOT, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == []
