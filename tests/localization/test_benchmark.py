"""The localization benchmark's kidnapped-robot trials give every robot its 10 m of driving."""

from __future__ import annotations

import pytest

from executive.pluginmanager import load_catalog
from plugins.benchmarks.localization import kidnapped_trial


@pytest.mark.parametrize("seed", [7025, 7042])
def test_a_start_near_the_end_still_drives_10_m_and_is_found(robobench, vs, seed) -> None:
    # these start less than a metre before the end they face: the old trial turned round and
    # stopped after about a metre of driving, before the search could decide
    assert kidnapped_trial(robobench, seed, catalog=load_catalog(), vs=vs)
