"""Session set-up: lgcf's portable numeric kernels, a private explicit-law cache, the compile note counted as
given, the ``slow`` marker and the
``--fuzz-long`` option."""

import os

# isort: off
import lgcf  # noqa: F401  (first, before anything loads numpy: fixes the BLAS and SIMD kernels, see lgcf)
# isort: on

import pytest
from hypothesis import settings


def pytest_addoption(parser):
    parser.addoption("--fuzz-long", action="store_true",
                     help="fuzz for long (tests/test_fuzz.py): 20000 random cases per input kind (LGCF_FUZZ_EXAMPLES "
                          "sets another count), no deadline")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: a test of many seconds (the program in subprocesses, a study, examples, "
                                       "a browser, fuzzing); run by default and in CI, left out by -m 'not slow'")
    if config.getoption("--fuzz-long"):
        examples = int(os.environ.get("LGCF_FUZZ_EXAMPLES", "20000"))
        settings.register_profile("fuzz-long", max_examples=examples, deadline=None, database=None)
        settings.load_profile("fuzz-long")
        os.environ["LGCF_FUZZ_LONG"] = "1"  # read by tests/test_fuzz.py when it is imported


@pytest.fixture(scope="session", autouse=True)
def law_cache(tmp_path_factory):
    """Point ``LGCF_CACHE_DIR`` (:func:`lgcf.position.empc.cache_dir`) at a folder of this session, so no test
    reads or writes ``~/.cache/lgcf``. The xdist workers of one run share one folder (the parent of their
    base temporaries; the cache writes by atomic rename), and child processes inherit it."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / "lgcf-cache"
    folder.mkdir(exist_ok=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("LGCF_CACHE_DIR", str(folder))
        yield folder


@pytest.fixture(scope="session", autouse=True)
def compile_note_given():
    """The one line a command prints before its first compilation (:data:`lgcf.jit.COMPILE_NOTE`) counts as
    given in the session's processes: whichever test first compiles a kernel in a process would otherwise find
    it on its stderr. tests/test_startup.py checks the note in processes of its own."""
    from lgcf.jit import compile_note

    compile_note.given = True
