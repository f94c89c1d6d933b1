"""The one-time compile is announced while it runs, and a cache load is silent."""

from __future__ import annotations

import time

from campaign import kernels


def test_a_slow_compile_is_announced_and_timed(monkeypatch, capsys):
    monkeypatch.setattr(kernels, "NOTE_AFTER", 0.05)
    monkeypatch.setattr(kernels, "compile_kernels", lambda arm: time.sleep(0.3))
    took = kernels.compile_first(object(), "clutter-x")
    err = capsys.readouterr().err.splitlines()
    assert took >= 0.3 and len(err) == 2
    assert err[0].startswith("clutter-x: compiling the controllers' numba kernels")
    assert err[1] == "clutter-x: numba kernels compiled in 0 s"
    assert all(kernels.is_compile_note(line) for line in err)


def test_a_cache_load_says_nothing(monkeypatch, capsys):
    monkeypatch.setattr(kernels, "NOTE_AFTER", 0.5)
    monkeypatch.setattr(kernels, "compile_kernels", lambda arm: None)
    kernels.compile_first(object(), "clutter-x")
    assert capsys.readouterr().err == ""
