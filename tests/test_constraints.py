"""scripts/constraints.txt pins every dependency the package and its dev tools name.

CI installs with it (scripts/_venv.sh), so that a fresh machine tests main with the
versions main was checked with. A dependency added to pyproject.toml without a pin would
install at whatever version is newest that day.
"""

from __future__ import annotations

import re
from pathlib import Path

import tomllib

ROOT = Path(__file__).parents[1]


def _name(requirement: str) -> str:
    """The normalised distribution name of a requirement string (PEP 503)."""
    match = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement)
    assert match, requirement
    return re.sub(r"[-_.]+", "-", match.group(1)).lower()


def _pins() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in (ROOT / "scripts" / "constraints.txt").read_text("utf-8").splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        name, sep, version = line.partition("==")
        assert sep and version, f"not an exact pin: {line!r}"
        pins[_name(name)] = version
    return pins


def _requirements() -> list[str]:
    """The package's dependencies and its dev tools, as pyproject.toml names them."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["project"]
    return [*project["dependencies"], *project["optional-dependencies"]["dev"]]


def test_every_dependency_and_dev_tool_is_pinned() -> None:
    # tomli is for Python 3.10 only: not installed where the pins were taken (3.11)
    names = {_name(r) for r in _requirements() if "python_version < '3.11'" not in r}
    missing = sorted(names - set(_pins()))
    assert not missing, f"pin these in scripts/constraints.txt: {missing}"


def test_the_pins_agree_with_the_exact_versions_pyproject_names() -> None:
    pins = _pins()
    for requirement in _requirements():
        exact = re.search(r"==\s*([^\s;,]+)", requirement)
        if exact:
            assert pins[_name(requirement)] == exact.group(1), requirement
