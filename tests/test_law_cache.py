"""A cached explicit law is data read back: a file with the right name (its key) and damaged or edited
contents is refused when loaded (every index, shape, dtype, finiteness, the tree's acyclicity, the content
digest) and rebuilt with one line saying so, instead of crashing the process, hanging it or steering with
wrong numbers. Each crafted file is used by the console script in a child process with a time limit."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lgcf.errors import LgcfError
from lgcf.mpqp.law import ARRAYS, ExplicitLaw
from lgcf.params import FacilityParams
from lgcf.position.empc import explicit_law, law_file
from lgcf.position.formulation import axis_formulation

THETAS = np.array([[0.3, 0.1, 0.32], [1.0, -0.2, 0.95], [-0.5, 0.0, -0.5]])  # [X_u, v_prev, X_ref], feasible


def _first(a: np.ndarray, value) -> np.ndarray:
    out = a.copy()
    out.flat[0] = value
    return out


# each corruption: the array its check names, and the arrays it replaces (the others as built)
CORRUPTIONS = {
    "node child out of range": ("node_child", lambda a: {
        "node_child": np.where(a["node_child"] >= 0, a["node_child"] + 10**6, a["node_child"])}),
    "leaf index out of range": ("node_child", lambda a: {
        "node_child": np.where(a["node_child"] < 0, -10**6, a["node_child"])}),
    "leaf region out of range": ("leaf_regions", lambda a: {"leaf_regions": a["leaf_regions"] + 10**6}),
    "empty arrays": ("leaf_start", lambda a: {"leaf_start": np.zeros(0, dtype=np.int64),
                                              "leaf_regions": np.zeros(0, dtype=np.int64)}),
    "cycle in the tree": ("node_child", lambda a: {  # every leaf back to the root: a descent never ends
        "node_child": np.where(a["node_child"] < 0, 0, a["node_child"])}),
    "short gain table": ("law_F", lambda a: {"law_F": a["law_F"][:3].copy(), "law_g": a["law_g"][:3].copy()}),
    "nan normal": ("node_normal", lambda a: {"node_normal": _first(a["node_normal"], np.nan)}),
    "region start out of range": ("region_start", lambda a: {
        "region_start": np.r_[a["region_start"][:-1], len(a["region_g"]) + 500].astype(np.int64)}),
    "int32 indices": ("leaf_regions", lambda a: {"leaf_regions": a["leaf_regions"].astype(np.int32)}),
}
EDITED = {"law_g": lambda a: a["law_g"] + 0.5,  # a first move changed, every structure intact
          "z_g": lambda a: np.c_[a["z_g"][:, :1] + 0.5, a["z_g"][:, 1:]]}


@pytest.fixture(scope="module")
def built():
    """The trolley's law, built once; its first moves at THETAS."""
    law = explicit_law(axis_formulation(FacilityParams(), "trolley"), use_cache=False)
    u, region = law.evaluate_many(THETAS)
    assert (region >= 0).all()
    return law, u


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache folder of this test alone (a damaged entry is never seen by a test running beside it)."""
    monkeypatch.setenv("LGCF_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _damage(law: ExplicitLaw, change, digest_too: bool = False) -> Path:
    """Write ``law`` as the trolley's cache entry, then replace arrays by ``change(arrays)``; ``digest_too``:
    the digest rewritten for the damaged arrays, so that only the field checks can tell."""
    path = law_file(axis_formulation(FacilityParams(), "trolley"))
    path.parent.mkdir(parents=True, exist_ok=True)
    law.save(path)
    with np.load(path) as data:
        meta = json.loads(str(data["meta"]))
        arrays = {k: np.array(data[k]) for k in ARRAYS}
    arrays.update(change(arrays))
    if digest_too:
        from lgcf.mpqp.law import law_digest

        meta["digest"] = law_digest(arrays)
    with open(path, "wb") as fh:
        np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
    return path


@pytest.mark.slow
@pytest.mark.parametrize("kind", [*CORRUPTIONS, "edited value"])
def test_a_corrupt_cached_law_is_rebuilt_with_one_line(kind, built, cache, tmp_path):
    law, good = built
    change = (lambda a: {k: f(a) for k, f in EDITED.items()}) if kind == "edited value" else CORRUPTIONS[kind][1]
    path = _damage(law, change)
    np.savetxt(tmp_path / "theta.csv", THETAS, delimiter=",", header="X_u,v_prev,X_ref", comments="")
    script = Path(sys.executable).with_name("lgcf")
    try:
        proc = subprocess.run([str(script), "empc", "eval", "--axis", "trolley", "--input", tmp_path / "theta.csv",
                               "--output", tmp_path / "u.csv"], capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{kind}: the command hangs")
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-500:])
    u = np.loadtxt(tmp_path / "u.csv", skiprows=1)
    assert np.array_equal(u, good)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"lgcf: {path}: ") and "rebuilding" in lines[0], proc.stderr
    assert ExplicitLaw.load(path).n_regions == law.n_regions  # the entry was overwritten with the whole law


@pytest.mark.parametrize("kind", CORRUPTIONS)
def test_each_field_is_checked_even_under_a_matching_digest(kind, built, cache):
    name, change = CORRUPTIONS[kind]
    path = _damage(built[0], change, digest_too=True)
    with pytest.raises(LgcfError) as exc:
        ExplicitLaw.load(path)
    assert str(exc.value).startswith(f"{path}: {name}: ") and "\n" not in str(exc.value)


def test_an_edited_value_is_caught_by_the_digest(built, cache):
    path = _damage(built[0], lambda a: {k: f(a) for k, f in EDITED.items()})
    with pytest.raises(LgcfError, match="differ from the content digest"):
        ExplicitLaw.load(path)
    assert explicit_law(axis_formulation(FacilityParams(), "trolley")).meta["cached"] is False


def test_another_formulations_law_under_this_key_is_rebuilt(built, cache, caplog):
    law, good = built
    path = law_file(axis_formulation(FacilityParams(), "trolley"))
    path.parent.mkdir(parents=True)
    ExplicitLaw(*(getattr(law, k) for k in ARRAYS), meta={**law.meta, "key": "0" * 24}).save(path)
    again = explicit_law(axis_formulation(FacilityParams(), "trolley"))
    assert again.meta["cached"] is False and np.array_equal(again.evaluate_many(THETAS)[0], good)
    assert [r.getMessage() for r in caplog.records] == [
        f"{path}: holds the law of another formulation (key {'0' * 24!r}); rebuilding this cached explicit law"]


def test_a_law_saved_and_loaded_is_the_same_law(built, tmp_path):
    law, good = built
    law.save(tmp_path / "law.npz")
    back = ExplicitLaw.load(tmp_path / "law.npz")
    assert all(np.array_equal(getattr(back, k), getattr(law, k)) for k in ARRAYS)
    assert np.array_equal(back.evaluate_many(THETAS)[0], good)


@pytest.mark.parametrize("kind", ["fifo", "device link", "folder"])
def test_a_cache_entry_that_is_no_regular_file_is_refused_at_once(kind, cache, tmp_path):
    """A FIFO in a cached law's place used to block the command forever (the loader opened it); now it, a link
    to /dev/zero and a folder are refused with one line before anything is opened or written."""
    import os

    path = law_file(axis_formulation(FacilityParams(), "trolley"))
    path.parent.mkdir(parents=True)
    {"fifo": os.mkfifo, "device link": lambda p: p.symlink_to("/dev/zero"), "folder": Path.mkdir}[kind](path)
    np.savetxt(tmp_path / "theta.csv", THETAS, delimiter=",", header="X_u,v_prev,X_ref", comments="")
    script = Path(sys.executable).with_name("lgcf")
    try:
        proc = subprocess.run([str(script), "empc", "eval", "--axis", "trolley", "--input", tmp_path / "theta.csv",
                               "--output", tmp_path / "u.csv"], capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{kind}: the command hangs")
    assert proc.returncode == 2 and proc.stderr == (f"lgcf: error: cached explicit law {path}: exists and is not a "
                                                   "regular file\n"), proc.stderr
    assert not (tmp_path / "u.csv").exists() and sorted(p.name for p in path.parent.iterdir()) == [path.name]
