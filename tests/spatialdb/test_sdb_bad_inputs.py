"""One file per mistake under tests/data/buildings/bad/: exact ``path:line: `` and message.

Each file's first line is ``# expect: FILE:LINE: fragment`` (FILE relative to that folder:
the .sdb itself or the persons CSV it names).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from executive.errors import ConfigErrors
from executive.spatialdb import load_building
from tests.spatialdb.conftest import BAD

CASES = sorted(BAD.glob("*.sdb"))


def _expectation(path: Path) -> tuple[str, str]:
    first = path.read_text(encoding="utf-8").split("\n", 1)[0]
    assert first.startswith("# expect: "), f"{path.name} lacks its '# expect:' line"
    name, line, fragment = first.removeprefix("# expect: ").split(":", 2)
    return f"{BAD / name}:{int(line)}: ", fragment.strip()


def test_there_are_enough_cases() -> None:
    assert len(CASES) >= 15


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_bad_input_is_reported_with_its_line(path: Path) -> None:
    prefix, fragment = _expectation(path)
    with pytest.raises(ConfigErrors) as info:
        load_building(path)
    messages = [str(e) for e in info.value.errors]
    assert any(m.startswith(prefix) and fragment in m for m in messages), messages
    for m in messages:  # every message is one compiler-style line
        assert "\n" not in m and m.split(":", 2)[1].isdigit()
    assert "SECRET" not in str(info.value)
