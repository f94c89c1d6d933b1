"""In-flight markers are judged by the claims' liveness rule: a marker whose pid is gone, or
now belongs to another process (pid reuse), names a trial whose worker died."""

from __future__ import annotations

import socket
import subprocess
import sys

from campaign.markers import (
    clear_dead_inflight,
    dead_inflight,
    inflight_name,
    owner_alive,
    owner_tag,
    parse_tag,
    write_inflight,
)


def test_markers_of_live_dead_and_reused_processes(tmp_path):
    folder = tmp_path / ".inflight"
    mine = write_inflight(folder, "k-mine")
    assert mine.name == inflight_name() and mine.read_text() == f"k-mine\n{owner_tag()}"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    try:
        (folder / inflight_name(sleeper.pid)).write_text(f"k-live\n{owner_tag(sleeper.pid)}")
        (folder / inflight_name(dead.pid)).write_text(
            f"k-dead\n{socket.gethostname()} {dead.pid} 1")
        # Markers written before markers held a tag: judged by their pid.
        host = socket.gethostname()
        (folder / f"{host}-{sleeper.pid + 10**7}").write_text("k-old-dead")  # no such pid
        (folder / f"elsewhere.example-{dead.pid}").write_text("k-other-host")  # unknowable
        found = dead_inflight(folder)
        assert set(found) == {"k-dead", "k-old-dead"}
        clear_dead_inflight(folder)
        left = {f.name for f in folder.iterdir()}
        assert left == {mine.name, inflight_name(sleeper.pid), f"elsewhere.example-{dead.pid}"}
    finally:
        sleeper.kill()
        sleeper.wait()


def test_reused_pid_of_this_host_is_dead(tmp_path):
    folder = tmp_path / ".inflight"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        tag = owner_tag(sleeper.pid).rsplit(" ", 1)[0] + " 1"  # another start time
        folder.mkdir()
        (folder / inflight_name(sleeper.pid)).write_text(f"k-reused\n{tag}")
        assert set(dead_inflight(folder)) == {"k-reused"}
    finally:
        sleeper.kill()
        sleeper.wait()


def test_text_that_is_no_owner_tag_names_no_live_process():
    host = socket.gethostname()
    assert parse_tag(owner_tag()) is not None
    assert parse_tag("elsewhere.example 12 ?") == ("elsewhere.example", 12, "?")
    for bad in ["", "garbage!!", f"{host} 12", f"{host} x 1", "a 1 2 3", f"{host} 12 x",
                "h ١٢ 1"]:  # the last: non-ASCII digits
        assert parse_tag(bad) is None, bad
        assert not owner_alive(bad), bad
    assert owner_alive("elsewhere.example 12 34")  # another host's: cannot be checked
    assert owner_alive(owner_tag())
