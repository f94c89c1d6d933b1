"""PyBullet, imported once for the whole project without its build-time banner.

PyBullet's C module prints ``pybullet build time: ...`` on stderr when it is imported, in
every process (each worker's too), two or three times per command. The project imports it
only through here, with the process's stderr (file descriptor 2, where the C code writes)
pointed at the null device for the duration of the import: a failing import still raises
its ImportError, and nothing else is hidden.

Here too is the process's one client (:func:`client`, ``p.DIRECT``, connected lazily in
whichever process runs trials: the project's only global state), which every world kind's
scene builds in, or PyBullet's viewer in its place (:func:`connect_gui`).
"""

from __future__ import annotations

import os
from types import ModuleType

from clutterbench.errors import SceneError

__all__ = ["p", "client", "connect_gui", "static_body"]


def _import_quietly() -> ModuleType:
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to redirect: import it as it is
        import pybullet

        return pybullet
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)
    return pybullet


p = _import_quietly()

_CLIENT: int | None = None


def client() -> int:
    """This process's PyBullet client (connected on first use)."""
    global _CLIENT
    if _CLIENT is None or not p.isConnected(_CLIENT):
        _CLIENT = p.connect(p.DIRECT)
    return _CLIENT


def connect_gui() -> int:
    """Make this process's client PyBullet's viewer (``clutter-trial trial.gui=true``): the
    same physics, drawn in a window as it steps. Needs a display.

    Raises:
        SceneError: PyBullet could not open its window.
    """
    global _CLIENT
    if _CLIENT is not None and p.isConnected(_CLIENT):
        p.disconnect(_CLIENT)
    cid = p.connect(p.GUI)
    if cid < 0:
        raise SceneError("PyBullet could not open its viewer window (p.connect(p.GUI) "
                         "failed): is a display available?")
    p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=cid)
    _CLIENT = cid
    return cid


def static_body(cid: int, shape: int, position: list[float], friction: float) -> int:
    """A fixed body of one collision ``shape`` at ``position`` [m] in client ``cid``, with
    the given sliding friction; its body id."""
    body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                             basePosition=position, physicsClientId=cid)
    p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=cid)
    return body
