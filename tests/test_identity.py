"""Every seed and key comes from campaign.identity and carries the testbed revision and the
schema version: the tuner's keys too, so a tuning run resumed after a testbed change
cannot replay old evaluations as if they were new."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import pytest

import campaign.identity as identity
from campaign.identity import identity_json
from campaign.tune.config import CostConf, TrainingConf
from campaign.tune.objective import setting_key, training_trials
from worlds.params import TaskParams, WorldParams


def _blake(text: str, n: int) -> bytes:
    return hashlib.blake2b(text.encode(), digest_size=n).digest()


def test_seeds_are_the_documented_hashes():
    """Written out independently of the module: blake2b-64 of ``namespace/seed/n/i``, top
    63 bits. Stored trials' layout seeds depend on these staying as they are."""
    for seed, n, i in [(0, 20, 0), (3, 80, 149), (12345, 0, 7)]:
        want = int.from_bytes(_blake(f"layout/{seed}/{n}/{i}", 8), "big") >> 1
        assert identity.layout_seed(seed, n, i) == want
        want = int.from_bytes(_blake(f"tune/{seed}/{n}/{i}", 8), "big") >> 1
        assert identity.training_seed(seed, n, i) == want


def test_trial_key_is_the_hash_of_the_versioned_identity():
    ident = {"trial_index": 4, "layout_seed": 99, "controller": "naive", "world": "{}"}
    text = json.dumps({"schema": identity.SCHEMA_VERSION,
                       "testbed_revision": identity.TESTBED_REVISION,
                       "controller_revision": identity.CONTROLLER_REVISION, **ident},
                      sort_keys=True, separators=(",", ":"))
    assert identity.trial_key(ident) == _blake(text, 16).hex()


@pytest.mark.parametrize("constant", ["TESTBED_REVISION", "CONTROLLER_REVISION",
                                      "SCHEMA_VERSION"])
def test_every_key_changes_with_the_revision_and_the_schema(monkeypatch, constant):
    trials = training_trials(TrainingConf())
    args = (WorldParams(), TaskParams(), trials, CostConf(), {"H": 5})

    def keys() -> tuple[str, str, str]:
        s = setting_key(*args)  # the tuner's own path
        return (s, identity.evaluation_key(s, {"alpha": 1.0}),
                identity.trial_key({"trial_index": 0, "controller": "naive"}))

    now = keys()
    monkeypatch.setattr(identity, constant, getattr(identity, constant) + 1)
    bumped = keys()
    assert all(a != b for a, b in zip(now, bumped, strict=True))


def test_tuning_setting_key_depends_on_every_part():
    trials = training_trials(TrainingConf())
    base = setting_key(WorldParams(), TaskParams(), trials, CostConf(), {"H": 5})
    for args in [(WorldParams(n_objects=21), TaskParams(), trials, CostConf(), {"H": 5}),
                 (WorldParams(), TaskParams(f_threshold=6.0), trials, CostConf(), {"H": 5}),
                 (WorldParams(), TaskParams(), trials[:-1], CostConf(), {"H": 5}),
                 (WorldParams(), TaskParams(), trials, CostConf(), {"H": 6})]:
        assert setting_key(*args) != base


def test_the_solver_is_part_of_every_qp_trials_identity():
    """Two solvers' trials never share a key (the re-baseline rule, docs/benchmarks.md);
    the noise-floor perturbation too, and off it leaves the key alone."""
    from controllers.registry import make_params

    def key(name: str, **params) -> str:
        full = dataclasses.asdict(make_params(name, params))
        return identity.trial_key(identity_json(WorldParams(), TaskParams(), full))

    for name in ("dynamic_mpc", "quasistatic_mpc", "quasistatic_mpc_paper"):
        default = key(name)
        assert default == key(name, solver="daqp") != key(name, solver="piqp")
        assert key(name, perturb=1e-15) != default == key(name, perturb=None)
