"""The one-time compile is announced while it runs, and a cache load is silent."""

from __future__ import annotations

import os
import time
from types import SimpleNamespace

from campaign import kernels


def test_a_slow_compile_is_announced_and_timed(monkeypatch, capsys):
    monkeypatch.setattr(kernels, "kernels_cached", lambda: False)
    monkeypatch.setattr(kernels, "NOTE_AFTER", 0.05)
    monkeypatch.setattr(kernels, "compile_kernels", lambda arm: time.sleep(0.3))
    took = kernels.compile_first(object(), "clutter-x")
    err = capsys.readouterr().err.splitlines()
    assert took >= 0.3 and len(err) == 2
    assert err[0].startswith("clutter-x: compiling the controllers' numba kernels")
    assert err[1] == "clutter-x: numba kernels compiled in 0 s"
    assert all(kernels.is_compile_note(line) for line in err)


def test_a_cache_load_says_nothing(monkeypatch, capsys):
    monkeypatch.setattr(kernels, "kernels_cached", lambda: False)
    monkeypatch.setattr(kernels, "NOTE_AFTER", 0.5)
    monkeypatch.setattr(kernels, "compile_kernels", lambda arm: None)
    kernels.compile_first(object(), "clutter-x")
    assert capsys.readouterr().err == ""


def test_the_cache_is_warm_only_when_every_kernel_module_has_a_newer_index(tmp_path,
                                                                          monkeypatch):
    pkg = tmp_path / "pkg"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "plain.py").write_text("x = 1\n")  # no cached kernel: needs nothing
    src = pkg / "arm.py"
    src.write_text("@njit(cache=True)\ndef f(): pass\n")
    fake = SimpleNamespace(__path__=[str(pkg)])
    monkeypatch.setattr(kernels, "controllers", fake)
    monkeypatch.setattr(kernels, "worlds", SimpleNamespace(planar=fake))
    assert not kernels.kernels_cached()  # never compiled
    index = pkg / "__pycache__" / "arm.f-1.py311.nbi"
    index.write_text("")
    os.utime(index, (src.stat().st_mtime + 5,) * 2)
    assert kernels.kernels_cached()
    os.utime(src, (src.stat().st_mtime + 10,) * 2)  # the source changed since
    assert not kernels.kernels_cached()
    called = []
    monkeypatch.setattr(kernels, "compile_kernels", called.append)
    kernels.compile_first("arm", "clutter-x")
    assert called == ["arm"]
