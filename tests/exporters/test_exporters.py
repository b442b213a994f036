"""Layer V exports: every format writes non-trivial files and never a code."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import matplotlib.image
import numpy as np
import pytest

from executive.pluginmanager import load_catalog
from executive.spatialdb import load_building
from tests.conftest import BUILDINGS, run_ariadne

FORMATS = ("gnuplot", "svg", "png", "vrml")


@pytest.fixture(scope="module")
def robobench():
    return load_building(BUILDINGS / "robobench")


@pytest.fixture(scope="module")
def codes(robobench) -> list[str]:
    found = [entry.code.reveal() for c in robobench.corridors for entry in c.codes]
    assert found, "robobench has no codes to look for"
    return found


@pytest.fixture(scope="module")
def exports(robobench, tmp_path_factory) -> dict[str, list]:
    registry = load_catalog().registry("exporter")
    out = tmp_path_factory.mktemp("exports")
    return {fmt: registry.get(fmt)().export(robobench, out / fmt) for fmt in FORMATS}


def test_one_floor_plan_per_level(exports, robobench) -> None:
    levels = len(robobench.levels)
    assert len(exports["svg"]) == levels
    assert len(exports["png"]) == levels
    assert len(exports["gnuplot"]) == 2 * levels  # data + script per level
    assert len(exports["vrml"]) == 1


@pytest.mark.parametrize("fmt", ("gnuplot", "svg", "vrml"))
def test_no_code_in_any_text_export(exports, codes, fmt) -> None:
    for path in exports[fmt]:
        text = path.read_text(encoding="utf-8")
        # codes are tokens: look for them as whole words
        words = set(text.replace('"', " ").replace("'", " ").split())
        leaked = [c for c in codes if c in words]
        assert leaked == [], f"{path.name} contains codes"


def test_svg_has_corridor_numbers_and_rooms_as_text(exports, robobench) -> None:
    tree = ET.parse(exports["svg"][0])
    texts = {"".join(node.itertext()).strip() for node in tree.iter() if node.tag.endswith("text")}
    level0 = [c for c in robobench.corridors if not c.is_elevator and robobench.level_of(c) == 0]
    assert {str(c.number) for c in level0} <= texts
    offices = {o.designator for c in level0 for o in c.offices}
    assert any(designator in " ".join(texts) for designator in offices)


def test_png_is_a_real_picture(exports) -> None:
    image = matplotlib.image.imread(exports["png"][0])
    assert image.shape[0] > 500 and image.shape[1] > 500
    colours = np.unique((image[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 20  # walls, doors, rooms, text — not a blank canvas


def test_gnuplot_data_blocks_match_the_script(exports) -> None:
    data, script = exports["gnuplot"][0], exports["gnuplot"][1]
    blocks = data.read_text(encoding="utf-8").split("\n\n\n")
    indexed = [line for line in script.read_text(encoding="utf-8").split("index ")[1:]]
    assert len(indexed) == len(blocks)
    assert "set size ratio -1" in script.read_text(encoding="utf-8")


def test_vrml_is_vrml97_with_boxes_per_wall(exports, robobench) -> None:
    text = exports["vrml"][0].read_text(encoding="utf-8")
    assert text.startswith("#VRML V2.0 utf8\n")
    assert text.count("geometry Box") > sum(len(c.right_wall) for c in robobench.corridors)
    assert text.count("DEF Elevator") == sum(c.is_elevator for c in robobench.corridors)
    assert text.count("{") == text.count("}") and text.count("[") == text.count("]")


def test_overlay_paths_are_drawn(robobench, tmp_path) -> None:
    registry = load_catalog().registry("exporter")
    path = [(0, 0.0, -2.0), (0, 0.0, -8.0), (1, 0.0, -8.0), (0, 0.0, -12.0)]
    overlays = {
        "paths": {"robot-1": path},
        "markers": [
            {"level": 0, "x_m": 0.0, "y_m": -8.0, "label": "delivered", "kind": "delivery"}
        ],
    }
    vrml = registry.get("vrml")().export(robobench, tmp_path / "v", overlays=overlays)[0]
    assert "# path robot-1" in vrml.read_text(encoding="utf-8")
    gp = registry.get("gnuplot")().export(robobench, tmp_path / "g", overlays=overlays)
    assert "path robot-1" in gp[0].read_text(encoding="utf-8")
    assert "delivered" in gp[1].read_text(encoding="utf-8")


def test_export_cli_lists_written_files(tmp_path) -> None:
    result = run_ariadne(
        "building", "export", str(BUILDINGS / "tiny"), "--format", "svg", "-o", str(tmp_path)
    )
    assert result.returncode == 0, result.stderr
    written = result.stdout.split()
    assert written and all(p.endswith(".svg") for p in written)


def test_export_unknown_format_is_a_user_error(tmp_path) -> None:
    result = run_ariadne(
        "building", "export", str(BUILDINGS / "tiny"), "--format", "dxf", "-o", str(tmp_path)
    )
    assert result.returncode == 2
    assert "unknown export format 'dxf'" in result.stderr and "svg" in result.stderr
