"""Every third-party module the code imports is declared in pyproject.toml, and every
runtime dependency declared is imported.

The packages' module-level imports must be runtime dependencies; an import inside a
function (done when a feature is used, e.g. Dask) may come from an optional extra. Tests,
benchmarks and docs scripts may also use the ``[test]`` extra. An import is matched to the
distribution that provides it as installed (``yaml`` is PyYAML, ``PIL`` is Pillow).
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from collections.abc import Iterator
from importlib.metadata import distributions, packages_distributions
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PACKAGES = [pattern.rstrip("*")
            for pattern in PROJECT["tool"]["setuptools"]["packages"]["find"]["include"]]
SCRIPT_DIRS = ["tests", "benchmarks", "docs"]
#: Modules of this checkout: the packages and the scripts' sibling modules (conftest, ...).
LOCAL = set(PACKAGES) | {p.stem for d in SCRIPT_DIRS for p in (ROOT / d).glob("*.py")}


def _providers() -> dict[str, list[str]]:
    """Top-level module → distributions providing it, as installed. Also the modules a
    distribution installs in a prefix of its own that a ``.pth`` file puts on the path (pin
    ships ``pinocchio`` under ``cmeel.prefix/lib/python3.X/site-packages/``), which
    ``packages_distributions`` does not follow."""
    found = {k: list(v) for k, v in packages_distributions().items()}
    for dist in distributions():
        for f in dist.files or ():
            parts = f.parts
            if "site-packages" in parts[:-2]:
                top = parts[parts.index("site-packages") + 1].split(".")[0]
                names = found.setdefault(top, [])
                if dist.metadata["Name"] not in names:
                    names.append(dist.metadata["Name"])
    return found


PROVIDERS = _providers()


def _name(requirement: str) -> str:
    """The normalised distribution name of a requirement (PEP 503): ``PyYAML>=6`` -> pyyaml."""
    match = re.match(r"[A-Za-z0-9._-]+", requirement)
    assert match, requirement
    return re.sub(r"[-_.]+", "-", match.group()).lower()


RUNTIME = {_name(r) for r in PROJECT["project"]["dependencies"]}
EXTRAS = {extra: {_name(r) for r in reqs}
          for extra, reqs in PROJECT["project"]["optional-dependencies"].items()}


def _imports(path: Path) -> Iterator[tuple[str, bool]]:
    """(top-level module, imported at module level) for every absolute import of a file
    that is not of this checkout or the standard library."""
    tree = ast.parse(path.read_text())
    in_function = {id(node) for fn in ast.walk(tree)
                   if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef)
                   for node in ast.walk(fn)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        for name in names:
            top = name.split(".")[0]
            if top not in LOCAL and top not in sys.stdlib_module_names:
                yield top, id(node) not in in_function


def _files(*dirs: str) -> list[Path]:
    return sorted(p for d in dirs for p in (ROOT / d).rglob("*.py"))


def _undeclared(files: list[Path], allowed: set[str], lazy_allowed: set[str]) -> list[str]:
    bad = []
    for path in files:
        for module, top_level in _imports(path):
            provided_by = {_name(d) for d in PROVIDERS.get(module, [])}
            if not provided_by & (allowed if top_level else lazy_allowed):
                bad.append(f"{path.relative_to(ROOT)} imports {module} (from "
                           f"{sorted(provided_by) or 'no installed distribution'})")
    return bad


def test_the_packages_import_only_declared_dependencies() -> None:
    extras = set().union(*(v for k, v in EXTRAS.items() if k != "test"))
    assert _undeclared(_files(*PACKAGES), RUNTIME, RUNTIME | extras) == []


def test_tests_and_scripts_import_only_declared_dependencies() -> None:
    allowed = RUNTIME | EXTRAS["test"]
    assert _undeclared(_files(*SCRIPT_DIRS), allowed, allowed) == []


def test_every_runtime_dependency_is_imported() -> None:
    """A dependency nothing imports is a stale declaration (or a missing import check)."""
    used = {_name(d) for path in _files(*PACKAGES) for module, _ in _imports(path)
            for d in PROVIDERS.get(module, [])}
    assert RUNTIME - used == set()


@pytest.mark.parametrize(("source", "found"), [
    ("import yaml\n", [("yaml", True)]),
    ("def f():\n    from distributed import Client\n", [("distributed", False)]),
    ("import os\nfrom campaign.store import ResultStore\nfrom . import x\n", []),
])
def test_imports_are_found_and_placed(tmp_path: Path, source: str, found: list) -> None:
    path = tmp_path / "m.py"
    path.write_text(source)
    assert list(_imports(path)) == found
