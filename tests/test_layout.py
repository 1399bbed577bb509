"""The house's rules, read from the source: the physics packages import neither each other nor
coupling, and coupling's subpackages import one way (docs/architecture.md)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PHYSICS = ("dem", "thermal", "acoustic")
# coupling's layers, lowest first: a module may import its own layer and the layers below
LAYERS = [
    {"case"},
    {"record", "analysis", "output", "progress", "interrupt"},
    {"stages"},
    {"pipeline"},
    {"sweep", "report"},
    {"cli"},
]


def _imports(path: Path, top_level_only: bool):
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
            yield from (f"{node.module}.{a.name}" for a in node.names)


def _unit(module: str) -> str | None:
    """The layer unit of a coupling module: its subpackage, or its top-level module's name."""
    parts = module.split(".")
    return parts[1] if parts[0] == "coupling" and len(parts) > 1 else None


def _layer(unit: str) -> int:
    return next(i for i, units in enumerate(LAYERS) if unit in units)


def _modules(package: str):
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", PHYSICS)
def test_a_physics_package_imports_no_other_and_not_coupling(package):
    others = {"coupling", *PHYSICS} - {package}
    bad = [(p.relative_to(ROOT), m) for p in _modules(package) for m in _imports(p, top_level_only=False)
           if m.split(".")[0] in others]
    assert not bad, bad


def test_every_coupling_module_has_a_layer():
    units = {_unit("coupling." + ".".join(p.relative_to(ROOT / "coupling").with_suffix("").parts))
             for p in _modules("coupling") if p.name != "__init__.py" or p.parent != ROOT / "coupling"}
    known = set().union(*LAYERS)
    assert units <= known, units - known


def test_coupling_imports_point_down_the_layers():
    bad = []
    for p in _modules("coupling"):
        rel = p.relative_to(ROOT / "coupling").with_suffix("").parts
        if rel == ("__init__",):
            continue
        here = _layer(rel[0])
        for m in _imports(p, top_level_only=True):
            unit = _unit(m)
            if unit is not None and unit in set().union(*LAYERS) and _layer(unit) > here:
                bad.append(f"{'/'.join(rel)} imports {m}")
    assert not bad, bad
