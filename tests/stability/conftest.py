"""The ``run`` fixture of the stability tests (helpers: stability_support.py)."""

import pytest


@pytest.fixture
def run(tmp_path):
    """Run a case dict through the pipeline into tmp_path; returns the Result."""
    from coupling.case import resolve_case
    from coupling.pipeline import run_case

    def go(case: dict):
        return run_case(resolve_case(case, tmp_path), tmp_path, progress=False)
    return go
