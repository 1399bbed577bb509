"""The CF-1.10 (and UGRID-1.0) rules graindamp's NetCDF files are checked against.

Neither cfchecker nor cf-units is used: cf-units needs no system library, but it rejects CF's
``dB`` and would be one more locked dependency for a check of the few rules below, and
cfchecker needs the UDUNITS-2 library. So :func:`parse_units` checks the part of the UDUNITS-2
grammar the files use (products of units with a prefix and an integer power, a number, "/" and
"." as UDUNITS writes them) against UDUNITS-2's own unit symbols and names, and
:func:`problems` the rules, each an entry in the list it returns:

1. ``Conventions`` names CF-1.10.
2. Every data variable and coordinate has ``units``, except text, flag variables
   (``flag_values``), UGRID's topology and connectivity (``cf_role``), bounds variables (named
   by another's ``bounds``: CF lets them inherit) and integer index coordinates (0, 1, ..., n-1).
3. Every ``units`` parses (rule above); ``units = "dB"`` (CF's one exception to UDUNITS) comes
   with a ``reference`` attribute, a number and a unit that parse ("1 pW"; a bare number for
   a gain).
4. Every coordinate has a ``long_name``.
5. No global attribute holds a number but those in ``NUMERIC_GLOBALS`` (identifiers, not
   quantities), and none has a unit in its name (``_W_K``, ``_m2_s`` ...).
6. Flag variables: as many ``flag_meanings`` (blank-separated words) as ``flag_values``,
   distinct values of the variable's own type, and every value of the variable one of them
   or its ``_FillValue``.
7. UGRID: a ``cf_role = "mesh_topology"`` variable has ``topology_dimension``; its
   ``node_coordinates`` exist, on one dimension; its ``face_node_connectivity`` is an
   integer (faces, nodes per face) array with ``start_index`` 0 or 1 whose entries lie in
   [start_index, start_index + nodes); a variable with ``mesh`` names such a variable and has
   a ``location`` whose dimension it lies on.
"""

from __future__ import annotations

import re

import numpy as np
import xarray as xr

NUMERIC_GLOBALS = {"seed"}  # the case's random seed: an identifier

# UDUNITS-2 prefixes (udunits2-prefixes.xml), symbols and names
_PREFIX_SYMBOLS = ["da", "Y", "Z", "E", "P", "T", "G", "M", "k", "h", "d", "c", "m", "u", "µ", "n", "p", "f",
                   "a", "z", "y"]
_PREFIX_NAMES = ["yotta", "zetta", "exa", "peta", "tera", "giga", "mega", "kilo", "hecto", "deka", "deci",
                 "centi", "milli", "micro", "nano", "pico", "femto", "atto", "zepto", "yocto"]
# symbols of the base and derived SI units and the accepted units (udunits2-base.xml,
# -derived.xml, -accepted.xml), and "1"
_SYMBOLS = {"m", "kg", "g", "s", "A", "K", "mol", "cd", "rad", "sr", "Hz", "N", "Pa", "J", "W", "C", "V", "F",
            "ohm", "S", "Wb", "T", "H", "lm", "lx", "Bq", "Gy", "Sv", "degC", "min", "h", "d", "L", "t", "degree",
            "arc_degree", "percent", "1"}
_NAMES = {"meter", "metre", "kilogram", "gram", "second", "ampere", "kelvin", "mole", "candela", "radian",
          "steradian", "hertz", "newton", "pascal", "joule", "watt", "coulomb", "volt", "farad", "siemens",
          "weber", "tesla", "henry", "lumen", "lux", "becquerel", "gray", "sievert", "minute", "hour", "day",
          "liter", "litre", "tonne", "degree", "degrees", "percent"}
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_POWER = r"(?:\^|\*\*)?[+-]?\d+"
UNIT_RE = re.compile(rf"^(?P<unit>[A-Za-zµ_]+?)(?P<power>{_POWER})?$")
_UNIT_IN_NAME = re.compile(r"_(?:W|J|K|m|s|Hz|Pa|kg)(?:[0-9]|_|$)(?:[A-Za-z0-9_]*)$")


def _known(word: str) -> bool:
    if word in _SYMBOLS or word in _NAMES:
        return True
    for p in _PREFIX_SYMBOLS:
        if word.startswith(p) and word[len(p):] in _SYMBOLS - {"1", "percent", "degree", "arc_degree"}:
            return True
    return any(word.startswith(p) and word[len(p):] in _NAMES for p in _PREFIX_NAMES)


def parse_units(units: str) -> str | None:
    """None when ``units`` parses as UDUNITS-2 (the subset above, and CF's "dB"), else why not."""
    s = units.strip()
    if not s:
        return "empty units"
    if s == "dB":
        return None
    for factor in re.split(r"\s+|(?<=[A-Za-z0-9µ])[.*/](?=[A-Za-z0-9µ(])", s):
        if re.fullmatch(_NUMBER, factor):
            continue
        m = UNIT_RE.match(factor)
        if m is None or not _known(m.group("unit")):
            return f"{factor!r} in {units!r} is no UDUNITS-2 unit"
    return None


def _reference_problem(ref) -> str | None:
    if not isinstance(ref, str):
        return f"reference {ref!r} is not a text"
    head, _, unit = ref.strip().partition(" ")
    if not re.fullmatch(_NUMBER, head):
        return f"reference {ref!r} is not a number and a unit"
    return parse_units(unit) if unit else None  # a bare number: the reference of a gain


def _is_text(var) -> bool:
    return var.dtype.kind in "OSU"


def _is_index(var) -> bool:
    v = var.values
    return v.ndim == 1 and v.dtype.kind in "iu" and np.array_equal(v, np.arange(v.size))


def _flag_problems(name: str, var, values_too: bool = True) -> list[str]:
    out = []
    values = np.atleast_1d(np.asarray(var.attrs["flag_values"]))
    meanings = str(var.attrs.get("flag_meanings", "")).split()
    if len(meanings) != values.size:
        out.append(f"{name}: {values.size} flag_values but {len(meanings)} flag_meanings")
    if len(set(values.tolist())) != values.size or len(set(meanings)) != len(meanings):
        out.append(f"{name}: flag values or meanings repeat")
    if not values_too:  # decoded with a fill value: NaN in floats; checked as stored
        return out
    if values.dtype != var.dtype:
        out.append(f"{name}: flag_values are {values.dtype}, the variable {var.dtype}")
    data = np.asarray(var.values).ravel()
    fill = var.attrs.get("_FillValue", var.encoding.get("_FillValue"))
    allowed = set(values.tolist()) | ({fill.item() if hasattr(fill, "item") else fill} if fill is not None else set())
    stray = sorted(set(data.tolist()) - allowed)
    if stray:
        out.append(f"{name}: values {stray[:5]} are no flag value")
    return out


def _ugrid_problems(ds, name: str, var) -> list[str]:
    out = []
    a = var.attrs
    if a.get("topology_dimension") not in (1, 2, 3):
        out.append(f"{name}: topology_dimension {a.get('topology_dimension')!r} is not 1, 2 or 3")
    coords = str(a.get("node_coordinates", "")).split()
    if not coords or any(c not in ds.variables for c in coords):
        return out + [f"{name}: node_coordinates {coords} are not all variables"]
    node_dims = {ds[c].dims for c in coords}
    if len(node_dims) != 1 or len(next(iter(node_dims))) != 1:
        return out + [f"{name}: node coordinates lie on {node_dims}, not on one dimension"]
    node_dim = next(iter(node_dims))[0]
    n_nodes = ds.sizes[node_dim]
    faces = a.get("face_node_connectivity")
    if a.get("topology_dimension") == 2:
        if faces not in ds.variables:
            return out + [f"{name}: face_node_connectivity {faces!r} is no variable"]
        conn = ds[faces]
        start = conn.attrs.get("start_index", 0)
        idx = np.asarray(conn.values)
        if conn.ndim != 2 or idx.dtype.kind not in "iu":
            out.append(f"{faces}: not an integer (face, node) array")
        elif start not in (0, 1):
            out.append(f"{faces}: start_index {start!r} is not 0 or 1")
        elif idx.min() < start or idx.max() >= start + n_nodes:
            out.append(f"{faces}: indexes {idx.min()}..{idx.max()} outside {start}..{start + n_nodes - 1}")
        if a.get("face_dimension", conn.dims[0]) != conn.dims[0]:
            out.append(f"{name}: face_dimension {a.get('face_dimension')!r} is not {conn.dims[0]!r}")
    for vname, v in ds.variables.items():
        if v.attrs.get("mesh") != name:
            continue
        where = v.attrs.get("location")
        dim = {"node": node_dim, "face": ds[faces].dims[0] if faces in ds.variables else None}.get(where)
        if dim is None or dim not in v.dims:
            out.append(f"{vname}: location {where!r} on mesh {name} does not match its dimensions {v.dims}")
    return out


def problems(ds: xr.Dataset, filename: str = "") -> list[str]:
    """Every breach of the rules above in ``ds`` (opened from the file, CF decoding on)."""
    at = f"{filename}: " if filename else ""
    out = []
    if not str(ds.attrs.get("Conventions", "")).startswith("CF-1.10"):
        out.append("Conventions is not CF-1.10")
    bounds = {v.attrs["bounds"] for v in ds.variables.values() if "bounds" in v.attrs}
    bounds |= {v.encoding.get("bounds") for v in ds.variables.values() if v.encoding.get("bounds")}
    for name, var in ds.variables.items():
        a = var.attrs
        if name in ds.coords and "long_name" not in a:
            out.append(f"coordinate {name} has no long_name")
        if "flag_values" in a:
            out += _flag_problems(name, var, values_too="_FillValue" not in var.encoding)
        if a.get("cf_role") == "mesh_topology":
            out += _ugrid_problems(ds, name, var)
        units = a.get("units")
        if units is None:
            exempt = (_is_text(var) or "flag_values" in a or "cf_role" in a or name in bounds
                      or (name in ds.coords and _is_index(var)))
            if not exempt:
                out.append(f"{name} has no units")
            continue
        why = parse_units(str(units))
        if why:
            out.append(f"{name}: {why}")
        if units == "dB":
            why = _reference_problem(a.get("reference")) if "reference" in a else "dB without a reference"
            if why:
                out.append(f"{name}: {why}")
    for key, value in ds.attrs.items():
        numeric = not isinstance(value, (str, bytes)) and np.asarray(value).dtype.kind in "biuf"
        if numeric and key not in NUMERIC_GLOBALS:
            out.append(f"global attribute {key} = {value!r} is a number: a scalar variable with units instead")
        if _UNIT_IN_NAME.search(key):
            out.append(f"global attribute {key} has a unit in its name")
    return [at + p for p in out]


def file_problems(path) -> list[str]:
    """:func:`problems` of a NetCDF file (flag variables also checked as stored, undecoded)."""
    with xr.open_dataset(path) as ds:
        out = problems(ds.load(), path.name)
    with xr.open_dataset(path, mask_and_scale=False) as raw:
        for name, var in raw.variables.items():
            if "flag_values" in var.attrs:
                out += [f"{path.name} (as stored): {p}" for p in _flag_problems(name, var)]
    return list(dict.fromkeys(out))
