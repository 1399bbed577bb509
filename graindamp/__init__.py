"""graindamp in Python: run a case, check one, open the outputs of a run.

The functions a notebook or a script needs, in one place::

    import graindamp

    case = graindamp.check_case("cases/quickstart.toml", ["drive.gamma=2.5"])   # no compute
    r = graindamp.run_case("cases/quickstart.toml", "out", ["drive.gamma=2.5"])
    r.energy.share              # the energy distribution (share_half_width: its 95 % intervals)
    r = graindamp.load_result("out/quickstart")                                  # a finished run

A case is a path to a TOML case file, a dict of the same tables (the parsed TOML), or a
:class:`Case` already resolved. ``overrides`` are ``"dotted.key=value"`` strings, exactly
what ``graindamp run --set`` takes (``"drive.gamma=2.5"``, ``'case.fidelity="standard"'``).
A bad case or override raises :class:`CaseError`, whose one-line message names the key, the
value and what is allowed, before anything is computed.

:class:`Result` holds the Datasets of the output files (``dem``, ``energy``, ``acoustic``,
``thermal``, ``frames``; None where the run did not write one) and the manifest;
docs/outputs.md lists their variables, docs/physics.md what they mean.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from coupling.case import Case, load_case, resolve_case
from coupling.case.errors import CaseError
from coupling.output.files import package_version
from coupling.pipeline import Result, load_result
from coupling.pipeline import run_case as _run_case

__all__ = ["run_case", "load_result", "load_case", "check_case", "Result", "Case", "CaseError",
           "__version__"]


__version__ = package_version()


def _overrides(overrides) -> list[str]:
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    return list(overrides)


def check_case(case, overrides=None) -> Case:
    """Validate and resolve a case (path, dict or Case) with ``--set`` style overrides.

    Returns the resolved :class:`Case` (N, A, dt, materials, fidelity knobs filled in; its
    ``warnings`` say what a run should be careful about); raises :class:`CaseError` on a bad
    case, naming the key. Nothing is computed.
    """
    ov = _overrides(overrides)
    if isinstance(case, Case):
        return case.with_overrides(ov) if ov else case
    if isinstance(case, Mapping):
        return resolve_case(case, Path.cwd(), ov)
    if isinstance(case, (str, Path)):
        return load_case(case, ov)
    raise TypeError(f"a case is a path to a TOML file, a dict or a graindamp.Case, not {type(case).__name__}")


def run_case(case, out_dir="out", overrides=None, **options) -> Result:
    """Run a case (path, dict or Case) and write its outputs to ``out_dir/<case.name>/``.

    ``overrides``: ``"dotted.key=value"`` strings, as ``graindamp run --set``. ``options``
    go to :func:`coupling.pipeline.run_case`: ``progress`` (None: bars in a terminal, log
    lines without one; False: silent), ``resume`` (continue from a checkpoint of the same
    case, default True) and ``checkpoint_every`` (s of wall time, default 300).
    Raises :class:`CaseError` on a bad case before any compute, and
    ``dem.errors.InstabilityError`` if the run goes unstable (what it wrote is kept).
    """
    return _run_case(check_case(case, overrides), out_dir, **options)
