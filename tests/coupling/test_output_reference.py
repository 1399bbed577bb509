"""docs/outputs.md and its generator bench/output_reference.py, without rerunning its case.

The renderer is checked on a small synthetic Dataset; the committed doc is checked against
what the 60-ball DEM run of test_pipeline writes to energy.nc (a run of a few seconds).
"""

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from test_pipeline import small_case  # noqa: E402

from coupling.case import resolve_case
from coupling.pipeline import run_case

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "outputs.md"


def _script():
    spec = importlib.util.spec_from_file_location("output_reference", ROOT / "bench" / "output_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def ref():
    return _script()


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    return run_case(resolve_case(small_case()), tmp_path_factory.mktemp("run"), progress=False)


def _synthetic():
    return xr.Dataset(
        {"power": (("time",), [1.0, 2.0], {"units": "W", "long_name": "½ |F||V| cos φ", "method": "eq. 15"}),
         "count": ((), 3),
         "share": (("view", "form"), np.zeros((2, 2)), {"units": "1", "long_name": "a share\nof two lines"})},
        coords={"time": ("time", [0.0, 0.5], {"units": "s"}), "view": ["paper", "ledger"], "form": ["a", "b"]},
        attrs={"case": "demo", "seed": 3, "band_edges": np.array([20.0, 2.0e4])},
    )


def test_renderer_rows_name_dims_units_long_name(ref):
    rows = ref.variable_rows(_synthetic())
    assert rows == [
        "| `power` | time | W | ½ \\|F\\|\\|V\\| cos φ | `method` |",   # pipes escaped: one cell each
        "| `count` | (scalar) | — | — | — |",
        "| `share` | view, form | 1 | a share of two lines | — |",       # newlines folded
    ]
    assert ref.coordinate_rows(_synthetic()) == [
        "| `time` | time | s | — | 2 values |",
        "| `view` | view | — | — | [paper, ledger] |",
        "| `form` | form | — | — | [a, b] |",
    ]
    assert ref.attribute_rows(_synthetic().attrs) == [
        "| `case` | demo |", "| `seed` | 3 |", "| `band_edges` | [20, 20000] |"]


def test_renderer_section_holds_every_table(ref):
    text = ref.dataset_section("demo.nc", _synthetic(), "What demo.nc is.")
    lines = text.splitlines()
    assert lines[0] == "## demo.nc" and "What demo.nc is." in lines
    assert "Dimensions (size in this run): `time` 2, `view` 2, `form` 2." in lines
    for row in ref.variable_rows(_synthetic()) + ref.coordinate_rows(_synthetic()):
        assert row in lines
    # every table row has as many cells as its header
    for header in ("| variable |", "| coordinate |", "| attribute |"):
        start = next(i for i, line in enumerate(lines) if line.startswith(header))
        width = lines[start].count(" | ")
        for line in lines[start + 2:]:
            if not line.startswith("|"):
                break
            assert len(re.split(r"(?<!\\) \| ", line)) - 1 == width, line


def test_manifest_section_lists_top_level_keys(ref):
    text = ref.manifest_section({"case": {"name": "x", "seed": 1}, "status": "ok", "closure_relative": 1e-4})
    assert "| `case` | table | `name`, `seed` |" in text
    assert "| `status` | text | ok |" in text
    assert "| `closure_relative` | number | 0.0001 |" in text


def _section(text: str, name: str) -> str:
    start = text.index(f"\n## {name}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def test_doc_says_how_it_was_made():
    head = DOC.read_text().split("\n## ", 1)[0]
    assert "bench/output_reference.py" in head and "regenerate" in head
    assert re.search(r"on \d{4}-\d\d-\d\d \(\S+, \d+ cores\) at git commit [0-9a-f]{7,}", head)


def test_doc_lists_every_energy_variable_of_a_dem_run(result):
    section = _section(DOC.read_text(), "energy.nc")
    listed = set(re.findall(r"^\| `([^`]+)` \|", section, flags=re.M))
    e = xr.load_dataset(result.directory / "energy.nc")
    missing = sorted(set(e.data_vars) - listed)
    assert not missing, f"docs/outputs.md lacks energy.nc variables {missing}: rerun bench/output_reference.py"
    assert not sorted(set(e.coords) - listed)


def test_doc_has_a_section_for_every_file_a_dem_run_writes(result):
    text = DOC.read_text()
    # a run's .lock is no output
    for f in sorted(p.name for p in result.directory.iterdir() if p.is_file() and not p.name.startswith(".")):
        assert f"\n## {f}\n" in text, f
