"""CF-1.10 metadata of the NetCDF files: numbers as scalar variables, labelled coordinates, dB levels.

A number a file carries (a setting the run used, a diagnostic, a count) is a 0-d variable
with ``units`` and ``long_name``, not a global attribute with its unit in its name:
:func:`scalar_variables` turns the attributes a table of :class:`Number` names into such
variables (coupling.output.scalars holds the tables of each file). Strings stay attributes.
:func:`number` reads one back, also from files written before numbers were variables.
:func:`describe_coordinates` gives each label coordinate (mechanism, contact, band, ...) its
``long_name``. Levels are written as CF asks (coupling.stages.sound): ``units = "dB"`` and the
quantity the level refers to in ``reference`` ("1 pW"), not "dB re 1 pW", which no UDUNITS
parser reads. :func:`udunits` turns a case key's unit (coupling.case.schema, written
for people: "kg/m³") into a UDUNITS-2 string ("kg m-3").
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import numbers

import numpy as np

# long_name of the coordinates whose values are labels or indices, by coordinate name
LABELS = {
    "mechanism": "dissipation mechanism",
    "contact": "contact class",
    "wall": "container wall",
    "component": "Cartesian component",
    "band": "frequency band",
    "path": "sound path: from the particles through the wall, or the wall's own vibration",
    "form": "form of the supplied energy",
    "period": "drive period of the analysis window (index)",
    "microphone": "ISO 3744 microphone position (index)",
    "frequency": "frequency",
    "time": "time",
    "x": "x in the container frame",
    "y": "y in the container frame",
    "bounds": "lower and upper band edge",
    "outer_face": "outer face of the cup (modal wall model)",
    "mode": "mode of the cup below the frequency limit (index, by frequency)",
}

_MISSING = object()


@dataclass(frozen=True)
class Number:
    """How one numeric attribute becomes a scalar variable: its ``units`` (UDUNITS-2), its
    ``long_name``, the variable's ``name`` where it differs from the attribute's (the attribute's
    name less its unit suffix), a CF ``standard_name`` where one fits, and for a 0/1 flag its
    ``flag_meanings`` (``flag``; its units are "1", as energy.nc's ``steady``)."""

    units: str
    long_name: str
    name: str | None = None
    standard_name: str | None = None
    flag: str | None = None


def is_number(value) -> bool:
    """A number or an array of numbers (bool included: a flag), not a string."""
    if isinstance(value, (str, bytes)):
        return False
    if isinstance(value, (numbers.Number, np.bool_)):
        return True
    return isinstance(value, (np.ndarray, list, tuple)) and np.asarray(value).dtype.kind in "biuf"


def scalar_variable(value, spec: Number):
    """(dims, data, attrs) of the 0-d variable ``spec`` describes."""
    if not np.ndim(value) == 0:
        raise ValueError(f"{spec.name}: a scalar variable needs one number, not {value!r}")
    attrs = {"long_name": spec.long_name, "units": spec.units}
    if spec.flag is not None:
        value = np.int8(int(value))
        attrs.update(units="1", flag_values=np.array([0, 1], dtype=np.int8), flag_meanings=spec.flag)
    if spec.standard_name:
        attrs["standard_name"] = spec.standard_name
    return ((), value, attrs)


def scalar_variables(attrs: dict, table: dict) -> tuple[dict, dict]:
    """Split ``attrs`` into variables (the numbers ``table`` names) and the attributes left
    (strings, and numbers the table does not name)."""
    variables, rest = {}, {}
    for key, value in attrs.items():
        spec = table.get(key)
        if spec is None or not is_number(value):
            rest[key] = value
            continue
        name = spec.name or key
        variables[name] = scalar_variable(value, replace(spec, name=name))
    return variables, rest


def move_numbers(ds, table: dict):
    """``ds`` with the global attributes ``table`` names as scalar variables. A variable of that
    name already there must hold the same value (the attribute was a copy of it): it is kept."""
    variables, rest = scalar_variables(ds.attrs, table)
    new = {}
    for name, (dims, data, attrs) in variables.items():
        if name in ds.variables:
            if not np.array_equal(np.asarray(ds[name].values, float), np.asarray(data, float), equal_nan=True):
                raise ValueError(f"attribute for {name!r} differs from the variable {name!r} "
                                 f"({data!r} vs {ds[name].values!r}): give it another name")
            continue
        new[name] = (dims, data, attrs)
    out = ds.assign(new)
    out.attrs = rest
    return out


def number(ds, name: str, default=_MISSING):
    """The number ``name`` of a Dataset: its scalar variable, or its global attribute in a file
    written before numbers were variables; ``default`` when it has neither (KeyError without one)."""
    if name in ds.variables:
        v = ds[name].values
        return v.item() if v.ndim == 0 else v
    if name in ds.attrs:
        return ds.attrs[name]
    if default is _MISSING:
        raise KeyError(name)
    return default


def text(ds, name: str, default: str = "") -> str:
    """The string ``name`` of a Dataset: its variable, or its global attribute (older files)."""
    if name in ds.variables:
        return str(ds[name].values.item() if ds[name].ndim == 0 else ds[name].values)
    return str(ds.attrs.get(name, default))


def describe_coordinates(ds):
    """``ds`` with a ``long_name`` on every coordinate :data:`LABELS` names that has none (set on
    a shallow copy: ``ds`` is untouched)."""
    out = ds.copy(deep=False)
    for name in out.coords:
        if "long_name" not in out[name].attrs and name in LABELS:
            out[name].attrs = {**out[name].attrs, "long_name": LABELS[name]}
    return out


# case-key units (coupling.case.schema, for people) in UDUNITS-2 spelling
_SCHEMA_UNITS = {"kg/m³": "kg m-3", "W/(m K)": "W m-1 K-1", "J/(kg K)": "J kg-1 K-1", "m/s²": "m s-2",
                 "W/(m² K)": "W m-2 K-1"}


def udunits(unit: str) -> str:
    """A case key's unit as UDUNITS-2 writes it ("" is dimensionless: "1")."""
    unit = unit.strip()
    if not unit:
        return "1"
    return _SCHEMA_UNITS.get(unit, unit)
