"""The plugin architecture: discovery through entry points, listing, duplicates, hooks."""

from __future__ import annotations

import inspect
import json
import os
import re
import subprocess
import sys
import tomllib

import pytest

from executive import hookspecs
from executive.errors import PluginError
from executive.pluginmanager import KINDS, make_catalog
from tests.conftest import DATA, ROOT, run_ariadne

THIRDPARTY = DATA / "thirdparty"
CLASH = DATA / "thirdparty_clash"


def _pythonpath(*folders: os.PathLike[str]) -> dict[str, str]:
    return {"PYTHONPATH": os.pathsep.join(str(f) for f in folders)}


def test_every_hook_is_documented() -> None:
    specs = [name for name in dir(hookspecs) if name.startswith("register_")]
    assert {k.hook for k in KINDS} == set(specs)
    for name in specs:
        doc = inspect.getdoc(getattr(hookspecs, name)) or ""
        assert "Returns" in doc and "Example" in doc and "Called" in doc, name
        assert inspect.signature(getattr(hookspecs, name)).return_annotation != inspect._empty


def test_builtin_plugins_are_listed_with_their_distribution() -> None:
    result = run_ariadne("plugins", "--json")
    assert result.returncode == 0, result.stderr
    entries = json.loads(result.stdout)
    assert entries, "no built-in plugins found"
    for entry in entries:
        assert set(entry) == {"layer", "kind", "name", "distribution", "module"}
    builtin = [e for e in entries if e["module"].startswith("plugins.")]
    assert builtin and all(e["distribution"] == "ariadne-executive" for e in builtin)


def test_third_party_plugin_is_listed_and_used(tmp_path) -> None:
    env = _pythonpath(THIRDPARTY)
    listed = run_ariadne("plugins", "--json", env=env)
    assert listed.returncode == 0, listed.stderr
    acme = [e for e in json.loads(listed.stdout) if e["distribution"] == "acme-ariadne"]
    # every registration hook is exercised by the fixture plugin
    assert {e["kind"] for e in acme} == {k.kind for k in KINDS}
    exporter = next(e for e in acme if e["kind"] == "exporter")
    assert exporter == {
        "layer": "V",
        "kind": "exporter",
        "name": "acme_outline",
        "distribution": "acme-ariadne",
        "module": "acme_ariadne",
    }
    used = run_ariadne(
        "building", "export", str(ROOT / "buildings" / "tiny"), "--format", "acme_outline",
        "-o", str(tmp_path), env=env,
    )
    assert used.returncode == 0, used.stderr
    outline = (tmp_path / "outline.txt").read_text(encoding="utf-8").splitlines()
    assert len(outline) >= 4 and outline[0].split()[0].isdigit()
    bench = run_ariadne("bench", "acme-count", "--json", env=env)
    assert json.loads(bench.stdout)["figures"] == {"counted": 1000.0}


def test_two_plugins_claiming_one_name_is_an_error_naming_both() -> None:
    result = run_ariadne("plugins", env=_pythonpath(THIRDPARTY, CLASH))
    assert result.returncode == 2
    line = result.stderr.strip()
    assert "\n" not in line and "Traceback" not in result.stderr
    assert "acme_outline" in line and "acme-ariadne" in line and "acme-clash" in line


def test_unknown_hook_is_rejected() -> None:
    class Misspelled:
        @hookspecs.hookimpl
        def register_sensor(self):  # no such hook: register_sensors
            return []

    with pytest.raises(PluginError, match="unknown hook"):
        make_catalog([("misspelled", Misspelled())], load_entry_points=False)


def test_wrong_base_class_is_rejected() -> None:
    class NotAnExporter:
        name = "bogus"

    class Wrong:
        @hookspecs.hookimpl
        def register_exporters(self):
            return [NotAnExporter]

    with pytest.raises(PluginError, match="not a Exporter subclass"):
        make_catalog([("wrong", Wrong())], load_entry_points=False)


def test_every_plugin_module_has_an_entry_point() -> None:
    with open(ROOT / "pyproject.toml", "rb") as handle:
        project = tomllib.load(handle)["project"]
    registered = set(project["entry-points"]["ariadne"].values())
    implementing = set()
    for path in (ROOT / "plugins").rglob("*.py"):
        if re.search(r"^@hookimpl", path.read_text(encoding="utf-8"), re.MULTILINE):
            implementing.add(".".join(path.relative_to(ROOT).with_suffix("").parts))
    assert implementing, "no plugin modules found"
    assert implementing == registered


def test_executive_never_imports_plugins_by_name() -> None:
    pattern = re.compile(r"^\s*(from|import)\s+plugins\b", re.MULTILINE)
    offenders = [
        str(p.relative_to(ROOT))
        for p in (ROOT / "executive").rglob("*.py")
        if pattern.search(p.read_text(encoding="utf-8"))
    ]
    assert offenders == []


#: Libraries too slow to import for a command that does not use them (each 0.3-1 s).
HEAVY_LIBRARIES = ("numba", "matplotlib", "ortools", "rosbags", "fastapi", "paho")


def test_listing_the_plugins_imports_no_heavy_library() -> None:
    """Every command builds the catalog, which imports every plugin module: those modules
    import numba, matplotlib and the like when a plugin is used, not at import."""
    probe = (
        "import sys\n"
        "from executive.pluginmanager import load_catalog\n"
        "from executive.cli.main import app\n"
        "load_catalog()\n"
        f"print(sorted(m for m in {HEAVY_LIBRARIES!r} if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          cwd=ROOT, timeout=120, check=True)
    assert done.stdout.strip().splitlines()[-1] == "[]"
