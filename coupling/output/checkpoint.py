"""Checkpoint files that carry data and never code: one ``.npz`` read with ``allow_pickle=False``.

A checkpoint is a tree of plain values: dicts, lists, tuples, sets, strings, numbers, None,
NumPy arrays and scalars, and instances of the classes named in ``allowed`` (the recorders a
run keeps). Arrays go into the archive as its members; everything else goes into one JSON
document, the member ``__tree__``, in which an array is a reference to its member and an
instance is its class name with its attribute tree. Loading builds instances of allowed classes
only, with ``object.__new__`` and their saved attributes: no constructor, no ``__setstate__``,
no import of a name taken from the file. A class name the file gives that is not allowed, an
object array, or a malformed tree is a ``CheckpointError``.

The header (``format`` and ``identity``) is read and compared before any object is built, so a
checkpoint of another case or another layout is refused without being decoded.

Files are written to a unique temporary name beside the target (created owner-only by
``tempfile.mkstemp``), flushed to disk and renamed over the target: a killed write never
leaves a checkpoint that looks complete, and two writers never share a temporary file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import tempfile
import zipfile

import numpy as np

TREE = "__tree__"
_MARK = "__gd__"  # the key that tags an encoded non-JSON node


class CheckpointError(ValueError):
    """A checkpoint file that is not one this code wrote (malformed, or naming a class it does not allow)."""


def _encode(obj, arrays: dict, classes: dict):
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, float)) and type(obj) in (int, float):
        return obj
    if isinstance(obj, np.ndarray):
        if obj.dtype.hasobject:
            raise CheckpointError("an object array cannot be stored without pickle")
        key = f"a{len(arrays)}"
        arrays[key] = obj
        return {_MARK: "array", "key": key}
    if isinstance(obj, np.generic):
        key = f"a{len(arrays)}"
        arrays[key] = np.asarray(obj)
        return {_MARK: "scalar", "key": key}
    if isinstance(obj, dict):
        if all(isinstance(k, str) and k != _MARK for k in obj):
            return {k: _encode(v, arrays, classes) for k, v in obj.items()}
        return {_MARK: "dict", "items": [[_encode(k, arrays, classes), _encode(v, arrays, classes)]
                                         for k, v in obj.items()]}
    if isinstance(obj, list):
        return [_encode(v, arrays, classes) for v in obj]
    if isinstance(obj, tuple):
        return {_MARK: "tuple", "items": [_encode(v, arrays, classes) for v in obj]}
    if isinstance(obj, (set, frozenset)):
        return {_MARK: "set", "items": [_encode(v, arrays, classes) for v in obj]}
    name = classes.get(type(obj))
    if name is None:
        raise CheckpointError(f"{type(obj).__module__}.{type(obj).__qualname__} is not a checkpoint class")
    return {_MARK: "object", "class": name, "state": _encode(vars(obj), arrays, classes)}


def _decode(node, members, allowed: dict):
    if isinstance(node, list):
        return [_decode(v, members, allowed) for v in node]
    if not isinstance(node, dict):
        if node is None or isinstance(node, (bool, int, float, str)):
            return node
        raise CheckpointError(f"unexpected node {type(node).__name__}")
    kind = node.get(_MARK)
    if kind is None:
        return {k: _decode(v, members, allowed) for k, v in node.items()}
    if kind in ("array", "scalar"):
        key = node.get("key")
        if key not in members:
            raise CheckpointError(f"array member {key!r} missing")
        a = members[key]
        return a[()] if kind == "scalar" else a
    if kind in ("tuple", "set", "dict"):
        items = node.get("items")
        if not isinstance(items, list):
            raise CheckpointError(f"malformed {kind}")
        if kind == "dict":
            if not all(isinstance(p, list) and len(p) == 2 for p in items):
                raise CheckpointError("malformed dict")
            return {_hashable(_decode(k, members, allowed)): _decode(v, members, allowed) for k, v in items}
        values = [_decode(v, members, allowed) for v in items]
        return tuple(values) if kind == "tuple" else {_hashable(v) for v in values}
    if kind == "object":
        cls = allowed.get(node.get("class"))
        if cls is None:
            raise CheckpointError(f"class {node.get('class')!r} is not allowed in a checkpoint")
        state = _decode(node.get("state"), members, allowed)
        if not isinstance(state, dict):
            raise CheckpointError("malformed object state")
        obj = object.__new__(cls)
        obj.__dict__.update(state)
        return obj
    raise CheckpointError(f"unknown node kind {kind!r}")


def _hashable(v):
    if isinstance(v, (list, dict, set, np.ndarray)):
        raise CheckpointError("unhashable key")
    return v


def write(path, header: dict, state, allowed: dict):
    """Write ``state`` (a tree of plain values and instances of ``allowed``' classes) with ``header``.

    ``allowed`` maps names to classes; the same mapping reads the file back."""
    path = Path(path)
    arrays: dict = {}
    classes = {cls: name for name, cls in allowed.items()}
    tree = {"header": header, "state": _encode(state, arrays, classes)}
    arrays[TREE] = np.frombuffer(json.dumps(tree, allow_nan=True).encode(), dtype=np.uint8)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read(path, expect: dict, allowed: dict):
    """The state saved in ``path`` if its header equals ``expect`` on every key of ``expect``.

    Returns ``(state, None)``, or ``(None, reason)`` when the file belongs to another case or
    layout, or is not a checkpoint this code wrote; no object is built in that case."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            if TREE not in npz.files:
                return None, "not a graindamp checkpoint (no tree)"
            tree = json.loads(npz[TREE].tobytes().decode())
            header = tree.get("header") if isinstance(tree, dict) else None
            if not isinstance(header, dict):
                return None, "not a graindamp checkpoint (no header)"
            for key, value in expect.items():
                if header.get(key) != value:
                    return None, f"its {key} differs from this run's"
            members = {k: npz[k] for k in npz.files if k != TREE}
        return _decode(tree.get("state"), members, allowed), None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, UnicodeDecodeError) as exc:
        # CheckpointError is a ValueError; so is an object array refused by allow_pickle=False
        return None, f"unreadable ({type(exc).__name__}: {str(exc)[:120]})"
