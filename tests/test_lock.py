"""requirements.lock, the pinned install of `make venv`, agrees with pyproject.toml."""

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _name(s: str) -> str:
    return re.sub(r"[-_.]+", "-", s).lower()


def _pins(lines) -> dict:
    out = {}
    for line in lines:
        m = re.match(r"^([A-Za-z0-9][A-Za-z0-9._-]*)(?:\[[^\]]*\])?==([^\s;#]+)\s*(?:;\s*(.*))?$", line.strip())
        if m:  # a universal lock may pin one package twice, for different Pythons
            out.setdefault(_name(m.group(1)), set()).add(m.group(2))
    return out


def test_every_pyproject_pin_is_the_locked_version():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = _pins(project["dependencies"] + project["optional-dependencies"]["test"])
    locked = _pins((ROOT / "requirements.lock").read_text().splitlines())
    assert wanted, "pyproject.toml pins nothing"
    for name, version in wanted.items():
        assert name in locked, f"{name} is in pyproject.toml but not in requirements.lock: run `make lock`"
        assert version <= locked[name], (f"{name}: pyproject.toml pins {version}, requirements.lock has "
                                         f"{sorted(locked[name])}: run `make lock`")
    # every locked line is an exact pin (no ranges): a cold install resolves nothing
    body = [l for l in (ROOT / "requirements.lock").read_text().splitlines() if l and not l.lstrip().startswith("#")]
    assert all("==" in l for l in body), [l for l in body if "==" not in l]
