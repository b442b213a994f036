"""Hostile names from a building file never become markup, code or terminal escapes.

The building is ROBO-BENCH with its name, a corridor name, office designators (and the
door signs and persons that refer to them) and a person's name replaced by markup, quotes,
ampersands, mathtext and terminal escape sequences (an OSC title change and a C1 CSI,
which click does not strip when output is not a terminal). Each exporter, the mission
server's tracking map and ``ariadne building check|show`` must keep them inert.
"""

from __future__ import annotations

import csv
import io
import json
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from executive.errors import ConfigError, UserError, escape_controls
from executive.fleet.api import create_app
from executive.fleet.bus import InProcessBus
from executive.fleet.server import FleetServer
from executive.pluginmanager import load_catalog
from executive.spatialdb import load_building
from tests.conftest import BUILDINGS, run_ariadne

OSC = "\x1b]0;pwned\x07"  # sets the terminal's title
CSI = "\x9b31m"  # the one-byte C1 CSI: red
SCRIPT = "<script>alert(1)</script>"
ATTRIBUTE = '"onload="x'
NAME = f'<i>robo&"bench{OSC}'  # the building's name (a file stem: no slash)
#: Whole tokens of robobench.sdb (and persons.csv doors) and their hostile replacements.
SUBSTITUTIONS = {
    "robobench": NAME,
    "C2-T11": SCRIPT,
    "C2-T12": ATTRIBUTE,
    "C2-T13": f"A&B{CSI}",
    "C2-T14": "<img/src/onerror=window.__pwned=1>",
    "C2-T15": r"$\undefined$",  # mathtext that matplotlib cannot parse
    "T0-Roboter": "<script>alert(2)</script>",
}
HOSTILE_DESIGNATORS = [v for k, v in SUBSTITUTIONS.items() if k.startswith("C2-")]


def write_hostile_building(folder: Path) -> Path:
    """Copy ROBO-BENCH into ``folder`` with hostile names; return the folder."""
    shutil.copytree(BUILDINGS / "robobench", folder)
    sdb = folder / "robobench.sdb"
    text = sdb.read_text(encoding="utf-8")
    for old, new in SUBSTITUTIONS.items():
        text = re.sub(rf"(?<!\S){re.escape(old)}(?!\S)", lambda _m, new=new: new, text)
    sdb.write_text(text, encoding="utf-8")
    persons = folder / "persons.csv"
    rows = list(csv.reader(io.StringIO(persons.read_text(encoding="utf-8"))))
    for row in rows[1:]:
        row[4] = SUBSTITUTIONS.get(row[4], row[4])
    rows[1][0], rows[1][1] = "<script>alert(3)</script>", f'"onload="x{OSC}'
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    persons.write_text(out.getvalue(), encoding="utf-8")
    return folder


@pytest.fixture(scope="module")
def hostile_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_hostile_building(tmp_path_factory.mktemp("hostile") / "robobench")


@pytest.fixture(scope="module")
def hostile(hostile_dir: Path):
    building = load_building(hostile_dir)
    assert building.name == NAME
    assert set(HOSTILE_DESIGNATORS) <= set(building.offices_by_designator)
    return building


def _export(building, fmt: str, out: Path, overlays=None) -> list[Path]:
    return load_catalog().registry("exporter").get(fmt)().export(building, out,
                                                               overlays=overlays)


def _no_raw_controls(text: str) -> None:
    assert escape_controls(text) == text, "raw control character in output"


#: Overlay labels that try to end a string or comment and start a command of their own.
EVIL_LABEL = 'r1"\nScript { url "javascript:alert(1)" }\nsystem("touch pwned")\n#'
OVERLAYS = {
    "paths": {EVIL_LABEL: [(0, 1.0, 1.0), (0, 2.0, 3.0)]},
    "markers": [{"level": 0, "x_m": 1.0, "y_m": 1.0, "label": EVIL_LABEL, "kind": "incident"}],
}


# --------------------------------------------------------------------------- the helper


def test_escape_controls_is_shared_and_idempotent() -> None:
    from executive import yamlfile

    assert yamlfile.escape_controls is escape_controls
    shown = escape_controls(f"a{OSC}b{CSI}\tc\nd\re")
    assert shown == "a\\x1b]0;pwned\\x07b\\x9b31m\tc\nd\re"
    assert escape_controls(shown) == shown
    assert escape_controls("x\ny\rz\t", one_line=True) == "x\\x0ay\\x0dz\t"


def test_errors_never_print_raw_controls() -> None:
    error = ConfigError(f"unknown section <{OSC}>\nforged: line", path=f"b{CSI}.sdb", line=3)
    assert str(error) == "b\\x9b31m.sdb:3: unknown section <\\x1b]0;pwned\\x07>\\x0aforged: line"
    assert str(UserError(f"no office {OSC}")) == "no office \\x1b]0;pwned\\x07"


# --------------------------------------------------------------------------- SVG


@pytest.fixture(scope="module")
def svg_files(hostile, tmp_path_factory) -> list[Path]:
    return _export(hostile, "svg", tmp_path_factory.mktemp("svg"), OVERLAYS)


def test_svg_export_is_xml_with_names_as_text(svg_files: list[Path]) -> None:
    texts: set[str] = set()
    for path in svg_files:
        raw = path.read_text(encoding="utf-8")
        assert "<script" not in raw and "<img" not in raw
        tree = ET.parse(path)  # raises on a raw control character or broken markup
        tags = {node.tag.rsplit("}", 1)[-1] for node in tree.iter()}
        assert not tags & {"script", "img", "foreignObject", "i"}
        assert not any(k.startswith("on") for node in tree.iter() for k in node.attrib)
        texts |= {"".join(n.itertext()) for n in tree.iter() if n.tag.endswith("text")}
    for designator in HOSTILE_DESIGNATORS:
        assert escape_controls(designator) in texts, designator
    assert any(t.startswith(escape_controls(NAME) + " — level 0") for t in texts)


# --------------------------------------------------------------------------- server


@pytest.fixture()
def client(hostile, tmp_path):
    fleet = FleetServer(db=tmp_path / "jobs.db", building=hostile, bus=InProcessBus(),
                        token="t0ken")
    fleet.start()
    with TestClient(create_app(fleet)) as c:
        yield c
    fleet.stop()


def test_track_svg_is_xml_with_names_as_text(client, hostile) -> None:
    titles: set[str] = set()
    for level in range(len(hostile.levels)):
        response = client.get(f"/api/floors/{level}/track.svg")
        assert response.status_code == 200
        assert "<script" not in response.text and "<img" not in response.text
        root = ET.fromstring(response.text)
        assert not any(node.tag.endswith(("script", "img")) for node in root.iter())
        assert not any(k.startswith("on") for node in root.iter() for k in node.attrib)
        titles |= {node.text or "" for node in root.iter() if node.tag.endswith("title")}
    for designator in HOSTILE_DESIGNATORS:
        assert escape_controls(designator) in titles, designator


def test_pages_escape_names(client) -> None:
    for page in ("/form", "/track", "/jobs"):
        html = client.get(page).text
        assert "<script>alert" not in html and "<i>robo" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in client.get("/form").text


# --------------------------------------------------------------------------- terminal


def test_building_check_and_show_print_no_raw_controls(hostile_dir: Path) -> None:
    check = run_ariadne("building", "check", str(hostile_dir))
    assert check.returncode == 0, check.stderr
    show = run_ariadne("building", "show", str(hostile_dir))
    assert show.returncode == 0, show.stderr
    assert "bench\\x1b]0;pwned" in show.stdout  # (the title may wrap)
    as_json = run_ariadne("building", "show", str(hostile_dir), "--json")
    assert json.loads(as_json.stdout)["name"] == NAME
    for result in (check, show, as_json):
        _no_raw_controls(result.stdout + result.stderr)


def test_building_check_errors_print_no_raw_controls(hostile_dir: Path, tmp_path) -> None:
    bad = tmp_path / "bad"
    shutil.copytree(hostile_dir, bad)
    sdb = bad / "robobench.sdb"
    sdb.write_text(f"<Evil{OSC}{CSI}>\nx\n</Evil{OSC}{CSI}>\n" + sdb.read_text("utf-8"),
                   encoding="utf-8")
    result = run_ariadne("building", "check", str(bad))
    assert result.returncode == 2
    assert "unknown section <Evil\\x1b]0;pwned\\x07\\x9b31m>" in result.stderr
    _no_raw_controls(result.stdout + result.stderr)
    persons = bad / "persons.csv"
    sdb.write_text(sdb.read_text("utf-8").split("\n", 3)[3], encoding="utf-8")
    persons.write_text(persons.read_text("utf-8") + f"Evil{OSC},Eve,,,Nowhere{CSI}\n",
                       encoding="utf-8")
    result = run_ariadne("building", "check", str(bad))
    assert result.returncode == 2 and "Nowhere" in result.stderr
    _no_raw_controls(result.stdout + result.stderr)


# --------------------------------------------------------------------------- VRML, gnuplot

#: A double-quoted string with backslash escapes, on one line (VRML's and gnuplot's).
_QUOTED = r'"(?:[^"\\\n]|\\.)*"'


def test_vrml_strings_and_comments_stay_well_formed(hostile, tmp_path) -> None:
    (wrl,) = _export(hostile, "vrml", tmp_path, OVERLAYS)
    text = wrl.read_text(encoding="utf-8")
    _no_raw_controls(text.replace("\n", ""))
    match = re.search(rf"^WorldInfo {{ title ({_QUOTED}) info \[ {_QUOTED} \] }}$",
                      text, re.MULTILINE)
    assert match, "WorldInfo is broken"
    assert json.loads(match.group(1)) == escape_controls(NAME)  # same escapes as JSON here
    for line in text.splitlines():
        assert line.startswith(("#", "Shape", "Transform", "DEF", "WorldInfo",
                                "NavigationInfo")), line
    (path_comment,) = [ln for ln in text.splitlines() if ln.startswith("# path ")]
    assert "Script" in path_comment  # the whole label stays in its comment


def test_gnuplot_strings_and_comments_stay_well_formed(hostile, tmp_path) -> None:
    written = _export(hostile, "gnuplot", tmp_path, OVERLAYS)
    shown: set[str] = set()
    for path in written:
        text = path.read_text(encoding="utf-8")
        _no_raw_controls(text.replace("\n", ""))
        lines = text.splitlines()
        if path.suffix == ".dat":
            assert all(not ln or ln.startswith("#") or re.match(r"-?[0-9.]+ -?[0-9.]+$", ln)
                       for ln in lines)
            continue
        for line in lines:
            assert line.startswith(("#", "set ", "plot ", "     ")), line
            if line.startswith("set label"):
                assert re.match(rf"set label ({_QUOTED}) at -?[0-9.]+,-?[0-9.]+ ", line), line
        for line in lines:
            if match := re.match(rf"set label ({_QUOTED})", line):
                shown.add(json.loads(match.group(1)))  # gnuplot's \\ and \" read as JSON's
    assert {escape_controls(d) for d in HOSTILE_DESIGNATORS} <= shown
    assert escape_controls(EVIL_LABEL, one_line=True) in shown


@pytest.mark.parametrize("name", ["../../outside/x", "/etc/passwd", "..", "\x1b]0;t\x07", ""])
def test_export_files_stay_in_their_folder(name: str, tmp_path: Path) -> None:
    """The building's name becomes a safe file stem (``Building.file_stem``): a ``/``, a
    ``..`` or a control character in it used to write outside the output folder or make
    gnuplot's file names differ from the files."""
    import dataclasses

    from executive.spatialdb import load_building

    building = dataclasses.replace(load_building(BUILDINGS / "robobench"), name=name)
    out = tmp_path / "out"
    registry = load_catalog().registry("exporter")
    for fmt in ("svg", "png", "gnuplot", "vrml"):
        for written in registry.get(fmt)().export(building, out):
            assert written.resolve().parent == out.resolve(), (fmt, written)
            assert re.fullmatch(r"[\w.-]+", written.name, flags=re.ASCII), written.name
            assert not written.name.startswith(".")
    assert not (tmp_path / "outside").exists()


def test_a_tab_quoted_from_a_building_file_is_escaped(tmp_path: Path) -> None:
    """The building fuzz found ``<\\tBuilding>``: the message quoted the tab raw (a tab is
    kept by ``escape_controls``, which the line-per-problem contract does not allow)."""
    sdb = tmp_path / "tab.sdb"
    sdb.write_text("<\tBuilding>\n", encoding="utf-8")
    done = run_ariadne("building", "check", str(sdb))
    assert done.returncode == 2
    [line] = done.stderr.strip().splitlines()
    assert "<\\x09Building>" in line and "\t" not in line
