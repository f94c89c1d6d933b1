"""The lock (``requirements/lock.txt``) is the environment the results were produced with:
it satisfies pyproject.toml's ranges, pins the checking tools as pyproject does, and — in
the locked environment (``CLUTTERBENCH_LOCKED=1``, set by .ci/run and the README's test
command) — is what is installed, so a drift is found by CI, not by a reader of the results.
"""

from __future__ import annotations

import os
import re
import tomllib
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pytest
from packaging.markers import Marker
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from clutterbench.environment import BIT_PACKAGES

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements" / "lock.txt"
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())

#: ``name==version`` at the start of a lock line, with an optional environment marker.
_PIN = re.compile(r"^([A-Za-z0-9._-]+)==([^\s;\\]+)\s*(?:;\s*([^\\]+?))?\s*\\?$")


def read_lock(path: Path = LOCK) -> list[tuple[str, str, str | None]]:
    """(canonical name, version, marker or None) of every pin of a lock file."""
    pins = []
    for line in path.read_text().splitlines():
        m = _PIN.match(line)
        if m:
            pins.append((canonicalize_name(m[1]), m[2], m[3]))
    return pins


def locked_here() -> dict[str, str]:
    """The lock's pins that apply to this interpreter and platform: name → version."""
    return {n: v for n, v, marker in read_lock() if marker is None or Marker(marker).evaluate()}


def _requirements() -> list[Requirement]:
    reqs = [*PROJECT["project"]["dependencies"], *PROJECT["project"]["optional-dependencies"]
            ["test"]]
    return [Requirement(r) for r in reqs]


def test_lock_parses_and_every_pin_has_a_hash():
    text = LOCK.read_text()
    pins = read_lock()
    assert len(pins) > 30, "the lock should pin the whole environment"
    # Each pin is followed by its hashes (pip's --require-hashes refuses any pin without).
    blocks = re.split(r"\n(?=[A-Za-z0-9])", text.split("\n", 2)[2])
    for block in blocks:
        if _PIN.match(block.splitlines()[0]):
            assert "--hash=sha256:" in block, block.splitlines()[0]


def test_lock_satisfies_pyproject():
    """A pyproject change without a new lock (a raised lower bound, a new dependency) fails
    here, not on a user's machine."""
    pins = locked_here()
    for req in _requirements():
        name = canonicalize_name(req.name)
        assert name in pins, f"{req}: not in requirements/lock.txt; regenerate it (README)"
        assert req.specifier.contains(pins[name], prereleases=True), (
            f"{req}: the lock pins {pins[name]}; regenerate it (README)")


def test_checking_tools_are_pinned_exactly_and_as_locked():
    pins = locked_here()
    for req in _requirements():
        name = canonicalize_name(req.name)
        if name in ("ruff", "mypy", "pytest", "hypothesis"):
            spec = str(req.specifier)
            assert spec.startswith("=="), f"{req}: a checking tool must be pinned exactly"
            assert spec[2:] == pins[name], f"{req}: the lock pins {pins[name]}"


def test_lock_holds_every_package_that_changes_trial_bits():
    pins = locked_here()
    for name in BIT_PACKAGES:
        assert name in pins, name
    # And what installs the project: pip and the build backend.
    assert {"pip", "setuptools"} <= set(pins)


@pytest.mark.skipif(os.environ.get("CLUTTERBENCH_LOCKED") != "1",
                    reason="not declared the locked environment: installed from "
                           "requirements/lock.txt, run with CLUTTERBENCH_LOCKED=1 (.ci/run "
                           "and the README's test command do)")
def test_installed_versions_are_the_locked_ones():
    drift = []
    for name, want in sorted(locked_here().items()):
        try:
            have = version(name)
        except PackageNotFoundError:
            have = "not installed"
        if have != want:
            drift.append(f"{name} {have} (lock: {want})")
    assert not drift, ("the environment differs from requirements/lock.txt: "
                       + "; ".join(drift) + ". Reinstall from the lock (README), or "
                       "regenerate the lock if the change is intended")


def test_the_license_is_an_spdx_expression_the_locked_setuptools_reads():
    """``project.license`` as a string (PEP 639): setuptools deprecated the table form and
    printed its warning on every install. Strings need setuptools >= 77, which the
    build-system's range asks for and the lock satisfies."""
    assert PROJECT["project"]["license"] == "MIT"
    (backend,) = [Requirement(r) for r in PROJECT["build-system"]["requires"]
                  if Requirement(r).name == "setuptools"]
    assert backend.specifier.contains("77.0") and not backend.specifier.contains("76.9")
    assert backend.specifier.contains(locked_here()["setuptools"])
