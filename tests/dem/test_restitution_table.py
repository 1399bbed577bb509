"""The calibrated restitution mapping's table (dem/data/calibrated_beta.json) holds exactly
what the inversion gives, is used instead of it, and is ignored where it cannot be trusted."""

import json

import pytest

from dem import restitution as R


@pytest.fixture
def fresh(monkeypatch):
    """calibrated_beta and the table without what earlier calls cached."""
    R._table.cache_clear()
    R.calibrated_beta.cache_clear()
    yield
    R._table.cache_clear()
    R.calibrated_beta.cache_clear()


@pytest.mark.parametrize("e", [0.3, 0.92, 0.05, 0.99])
def test_table_holds_the_inversions_bits(e):
    """0.3 (the settle) and 0.92 (the default) are the values runs use; the grid's ends."""
    table = R._table()
    assert len(table) == 95
    assert table[repr(e)] == R.solve_beta(e)


def test_table_is_used_instead_of_solving(fresh, monkeypatch):
    def no_solve(e):
        raise AssertionError(f"solved e = {e} that the table holds")
    monkeypatch.setattr(R, "solve_beta", no_solve)
    assert R.calibrated_beta(0.92) == R._table()["0.92"]
    assert R.realised_restitution(R.calibrated_beta(0.92)) == pytest.approx(0.92, rel=1e-9)


def test_value_off_the_grid_is_solved(fresh):
    e = 0.915
    assert repr(e) not in R._table()
    assert R.realised_restitution(R.calibrated_beta(e)) == pytest.approx(e, rel=1e-9)


def test_table_of_other_solver_settings_is_ignored(fresh, monkeypatch, tmp_path):
    data = json.loads(R.TABLE.read_text())
    data["solver"] = {**data["solver"], "rtol": 1e-6}
    data["beta"]["0.92"] = repr(-0.5)  # a value the inversion would never give
    path = tmp_path / "calibrated_beta.json"
    path.write_text(json.dumps(data))
    monkeypatch.setattr(R, "TABLE", path)
    assert R._table() == {}
    assert R.calibrated_beta(0.92) == R.solve_beta(0.92)


def test_missing_table_falls_back_to_solving(fresh, monkeypatch, tmp_path):
    monkeypatch.setattr(R, "TABLE", tmp_path / "absent.json")
    assert R.calibrated_beta(0.3) == R.solve_beta(0.3)
