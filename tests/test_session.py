"""The test session's set-up (tests/conftest.py): its own explicit-law cache, the slow marker."""

import os
from pathlib import Path

from lgcf.position.empc import cache_dir


def test_the_law_cache_is_the_sessions(law_cache, tmp_path_factory):
    assert cache_dir() == law_cache == Path(os.environ["LGCF_CACHE_DIR"])
    assert law_cache.is_dir() and Path.home() / ".cache" not in law_cache.parents
    base = tmp_path_factory.getbasetemp()
    assert law_cache.parent in (base, base.parent)  # the xdist workers of one run share the parent


def test_slow_is_a_registered_marker(pytestconfig):
    assert any(m.startswith("slow:") for m in pytestconfig.getini("markers"))
