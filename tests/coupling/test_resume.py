"""A run killed part-way resumes from its checkpoint and ends with an uninterrupted run's outputs."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from test_pipeline import small_case  # noqa: E402

from coupling.case import resolve_case
from coupling.pipeline import run_case
from dem.simulation import Simulation


def case():
    c = small_case("resume")
    c["case"]["physics"] = ["dem", "acoustic"]
    c["drive"]["analysis_periods"] = 3
    return resolve_case(c)


def auto_case():
    """Auto transient and window on the resume scene (with sound: the step that closes each
    auto period hands its forces on only when the window goes on)."""
    c = small_case("resume_auto", time_step_fraction=0.5)
    c["case"]["physics"] = ["dem", "acoustic"]
    c["drive"].update(transient_periods="auto", analysis_periods="auto")
    c["convergence"] = {"tolerance": 0.1, "max_transient_periods": 40, "max_analysis_periods": 40}
    return resolve_case(c)


@pytest.mark.parametrize("make_case, killed_in", [(case, "analysis"), (auto_case, "analysis"), (auto_case, "transient")],
                         ids=["fixed", "auto-window", "auto-transient"])
def test_killed_run_resumes_to_identical_outputs(tmp_path, monkeypatch, make_case, killed_in):
    case = make_case
    whole = run_case(case(), tmp_path / "whole", progress=False, checkpoint_every=0.0)

    real_run = Simulation.run
    calls = {"analysis": 0, "transient": 0}

    def dying_run(self, n_steps, record_every=0, **kw):
        # the drive's runs: transient periods record nothing, window periods record
        if n_steps > 1:
            calls["analysis" if record_every else "transient"] += 1
        if calls[killed_in] == 3 and not calls.get("killed"):
            calls["killed"] = True
            raise KeyboardInterrupt(f"killed in the third {killed_in} period")
        return real_run(self, n_steps, record_every, **kw)

    monkeypatch.setattr(Simulation, "run", dying_run)
    with pytest.raises(KeyboardInterrupt):
        run_case(case(), tmp_path / "cut", progress=False, checkpoint_every=0.0)
    out = tmp_path / "cut" / case().name
    assert (out / "checkpoint.npz").exists() and not (out / "energy.nc").exists()
    monkeypatch.setattr(Simulation, "run", real_run)

    resumed = run_case(case(), tmp_path / "cut", progress=False, checkpoint_every=0.0)
    assert resumed.manifest["resumed_from_checkpoint"] and not whole.manifest["resumed_from_checkpoint"]
    assert not (out / "checkpoint.npz").exists()
    for name in ("dem.nc", "energy.nc", "acoustic.nc", "frames.nc"):
        a = xr.load_dataset(whole.directory / name)
        b = xr.load_dataset(out / name)
        assert set(a.data_vars) == set(b.data_vars), name
        for v in a.data_vars:
            if a[v].dtype.kind in "fc":
                np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=f"{name}:{v}")
            else:
                assert (a[v].values == b[v].values).all(), f"{name}:{v}"
    m = json.loads((out / "manifest.json").read_text())
    assert m["dem"]["steps"] == whole.manifest["dem"]["steps"]


def test_a_checkpoint_of_another_case_is_not_used(tmp_path):
    from coupling.stages.dem import load_checkpoint, write_checkpoint
    write_checkpoint(tmp_path / "c.npz", case(), {"phase": "analysis"})
    assert load_checkpoint(tmp_path / "c.npz", case())["phase"] == "analysis"
    other = case().with_overrides(["drive.gamma=2.5"])
    assert load_checkpoint(tmp_path / "c.npz", other) is None


def _rewrite_tree(path, edit):
    """Rewrite a checkpoint's JSON tree with ``edit(tree)``, keeping its arrays."""
    with np.load(path, allow_pickle=False) as f:
        members = {k: f[k] for k in f.files}
    tree = json.loads(members.pop("__tree__").tobytes())
    edit(tree)
    with open(path, "wb") as fh:
        np.savez(fh, __tree__=np.frombuffer(json.dumps(tree).encode(), dtype=np.uint8), **members)


def test_a_checkpoint_of_another_format_is_not_used(tmp_path, caplog):
    from coupling.stages import dem as dem_run
    path = tmp_path / "c.npz"
    dem_run.write_checkpoint(path, case(), {"phase": "analysis"})
    assert dem_run.load_checkpoint(path, case()) == {"phase": "analysis"}
    # one written before the recorders changed shape (no format key, or an older one)
    _rewrite_tree(path, lambda t: t["header"].pop("format"))
    assert dem_run.load_checkpoint(path, case()) is None
    dem_run.write_checkpoint(path, case(), {"phase": "analysis"})
    _rewrite_tree(path, lambda t: t["header"].update(format=2))
    assert dem_run.load_checkpoint(path, case()) is None
    assert "format differs" in caplog.text and "starts afresh" in caplog.text
