"""Property test: any scenario text either loads or fails with FILE:LINE[:COL]: lines."""

from __future__ import annotations

import re
from pathlib import Path

import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from executive.errors import ConfigError, ConfigErrors
from executive.simulation.scenario import FAULT_KEYS, TOP_KEYS, parse_scenario
from tests.conftest import BUILDINGS

values = st.one_of(st.integers(-5, 50), st.floats(-2, 2, allow_nan=False),
                   st.sampled_from(["08:00", "25:00", "00:30", "x", "", "r1", "front"]),
                   st.lists(st.sampled_from(["r1", "r2", "charger", "post", 3]), max_size=3))
faults = st.fixed_dictionaries(
    {"at": st.sampled_from(["08:10", "bad", 30]),
     "kind": st.sampled_from([*FAULT_KEYS, "nonsense"])},
    optional={"elevator": values, "door": values, "robot": values, "duration": values,
              "laser": values, "by": values, "to": values, "colour": values})
scenarios = st.fixed_dictionaries(
    {"building": st.sampled_from([str(BUILDINGS / "robobench"), "nowhere"]),
     "duration": st.sampled_from(["01:00", "00:00", 90, "x"])},
    optional={"seed": values, "start": values, "robots": st.fixed_dictionaries(
        {}, optional={"count": values, "names": values, "start": values, "battery": values}),
        "faults": st.lists(faults, max_size=3), "scan_rate_hz": values,
        "people_per_floor": values, "bogus": values})


@settings(max_examples=150, deadline=None)
@given(scenarios)
def test_scenario_loads_or_reports_located_errors(data: dict) -> None:
    text = yaml.safe_dump(data, allow_unicode=True)
    path = Path("/tmp/fuzz/scenario.yaml")
    try:
        scenario = parse_scenario(text, path=path)
    except (ConfigError, ConfigErrors) as error:
        for line in str(error).splitlines():
            assert re.match(rf"{re.escape(str(path))}:\d+(:\d+)?: \S", line), line
        return
    assert scenario.duration_s > 0
    assert set(data) <= set(TOP_KEYS)
