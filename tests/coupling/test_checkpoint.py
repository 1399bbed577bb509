"""Checkpoints carry data, never code (coupling.output.checkpoint): what a file can and cannot make a run do."""

import json
import math
import os
import pickle
import stat
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from test_pipeline import small_case  # noqa: E402

from coupling.output import checkpoint
from coupling.case import resolve_case
from coupling.pipeline import run_case


class Holder:
    def __init__(self, **kw):
        self.__dict__.update(kw)


ALLOWED = {"tests.Holder": Holder}


class Payload:
    """Unpickling this runs a shell command that leaves a marker file."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_every_value_kind_round_trips_exactly(tmp_path):
    inner = Holder(a=np.arange(5, dtype=np.int32), t=(1, 2.5, "x"))
    state = {
        "floats": [0.1, math.inf, -0.0, 1e-300], "ints": [0, -3, 2**70], "flags": [True, False, None],
        "np_scalars": [np.float64(0.3), np.int64(7), np.float32(1.5), np.bool_(True)],
        "int_keys": {3: "three", 0: [1, 2]}, "tuple_keys": {(1, 2): 5}, "set": {4, 9, 1},
        "arrays": {"f": np.random.default_rng(1).random((3, 4)), "empty": np.zeros((0, 3)),
                   "c": np.array([1 + 2j]), "b": np.array([True, False])},
        "object": Holder(inner=inner, nested={"k": inner}), "__gd__x": "a key near the marker",
    }
    path = tmp_path / "c.npz"
    checkpoint.write(path, {"format": 1}, state, ALLOWED)
    back, reason = checkpoint.read(path, {"format": 1}, ALLOWED)
    assert reason is None
    assert back["floats"][:2] == [0.1, math.inf] and math.copysign(1, back["floats"][2]) < 0
    assert back["floats"][3] == 1e-300 and back["ints"] == [0, -3, 2**70] and back["flags"] == [True, False, None]
    for a, b in zip(back["np_scalars"], state["np_scalars"]):
        assert type(a) is type(b) and a == b
    assert back["int_keys"] == {3: "three", 0: [1, 2]} and list(back["int_keys"]) == [3, 0]
    assert back["tuple_keys"] == {(1, 2): 5} and back["set"] == {1, 4, 9}
    for k, a in state["arrays"].items():
        assert back["arrays"][k].dtype == a.dtype
        np.testing.assert_array_equal(back["arrays"][k], a)
    o = back["object"]
    assert type(o) is Holder and type(o.inner) is Holder and o.inner.t == (1, 2.5, "x")
    np.testing.assert_array_equal(o.nested["k"].a, np.arange(5))
    assert back["__gd__x"] == "a key near the marker"


def test_values_that_need_pickle_are_refused_at_write(tmp_path):
    with pytest.raises(checkpoint.CheckpointError):
        checkpoint.write(tmp_path / "c.npz", {}, {"x": np.array([object()])}, ALLOWED)
    with pytest.raises(checkpoint.CheckpointError):
        checkpoint.write(tmp_path / "c.npz", {}, {"f": len}, ALLOWED)
    assert list(tmp_path.iterdir()) == []  # no temporary file left behind


def test_a_class_the_reader_does_not_allow_is_never_built(tmp_path):
    path = tmp_path / "c.npz"
    checkpoint.write(path, {"format": 1}, {"o": Holder(x=1)}, ALLOWED)
    state, reason = checkpoint.read(path, {"format": 1}, {})
    assert state is None and "not allowed" in reason
    # a tree edited to name a dangerous callable is refused the same way
    with np.load(path, allow_pickle=False) as f:
        tree = json.loads(f["__tree__"].tobytes())
    tree["state"]["o"]["class"] = "os.system"
    with open(path, "wb") as fh:
        np.savez(fh, __tree__=np.frombuffer(json.dumps(tree).encode(), dtype=np.uint8))
    state, reason = checkpoint.read(path, {"format": 1}, ALLOWED)
    assert state is None and "'os.system' is not allowed" in reason


def test_the_header_is_compared_before_anything_is_decoded(tmp_path):
    path = tmp_path / "c.npz"
    checkpoint.write(path, {"format": 1, "case": "a"}, {"o": Holder(x=1)}, ALLOWED)
    # a reader allowing no class would fail on the object: the header refuses first
    state, reason = checkpoint.read(path, {"format": 1, "case": "b"}, {})
    assert state is None and reason == "its case differs from this run's"


def test_written_owner_only_atomically_under_unique_temporary_names(tmp_path, monkeypatch):
    path = tmp_path / "c.npz"
    checkpoint.write(path, {"format": 1}, {"x": 1}, ALLOWED)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    seen = []
    real = np.savez

    def dying(fh, **arrays):
        seen.append(os.readlink(f"/proc/self/fd/{fh.fileno()}"))
        real(fh, **arrays)
        raise KeyboardInterrupt("killed during the write")

    monkeypatch.setattr(np, "savez", dying)
    for _ in range(2):
        with pytest.raises(KeyboardInterrupt):
            checkpoint.write(path, {"format": 1}, {"x": 2}, ALLOWED)
    monkeypatch.setattr(np, "savez", real)
    assert len(set(seen)) == 2 and all(Path(n).parent == tmp_path for n in seen)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.npz"]  # no temporary left, target intact
    assert checkpoint.read(path, {"format": 1}, ALLOWED)[0] == {"x": 1}


@pytest.fixture(scope="module")
def planted(tmp_path_factory):
    """A run into a folder where someone planted code-carrying checkpoints under both names."""
    base = tmp_path_factory.mktemp("planted")
    case = resolve_case(small_case("planted"))
    out = base / "out" / "planted"
    out.mkdir(parents=True)
    markers = {name: base / f"ran_{name}" for name in ("pkl", "npz_pickle", "npz_object")}
    (out / "checkpoint.pkl").write_bytes(pickle.dumps({"state": Payload(markers["pkl"])}))
    result = {}
    for kind in ("npz_pickle", "npz_object"):
        target = out / "checkpoint.npz"
        if kind == "npz_pickle":  # a pickle under the new name
            target.write_bytes(pickle.dumps(Payload(markers[kind])))
        else:  # a real .npz whose member is a pickled object array
            with open(target, "wb") as fh:
                np.savez(fh, __tree__=np.array([Payload(markers[kind])], dtype=object))
        result[kind] = run_case(case, base / "out", progress=False)
    return markers, result


def test_a_planted_checkpoint_runs_nothing_and_the_run_starts_afresh(planted):
    markers, result = planted
    for name, marker in markers.items():
        assert not marker.exists(), f"the planted {name} checkpoint ran code"
    for r in result.values():
        assert r.manifest["status"] == "ok" and not r.manifest["resumed_from_checkpoint"]
