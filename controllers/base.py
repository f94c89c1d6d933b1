"""The controller interface: an observation in, a change of equilibrium angles out.

Controllers never touch the simulator. A testbed (``worlds/``) builds an :class:`Observation`
at every control tick (100 Hz in the paper), calls :meth:`Controller.step`, and adds the
returned ``dq_eq`` to the equilibrium angles q_eq that the joint impedance controller
(Eq. 1) tracks until the next tick.

Arm model quantities come from any object satisfying :class:`ArmModel`, such as
:class:`worlds.planar.arm.PlanarArm`; controllers depend on that protocol only.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Protocol

import numba
import numpy as np

__all__ = ["ArmModel", "Contacts", "Observation", "Command", "Controller", "waypoint_step"]


class ArmModel(Protocol):
    """What a controller may ask of the arm (see :class:`worlds.planar.arm.PlanarArm`)."""

    @property
    def q_min(self) -> np.ndarray:
        """Lower joint limits, (m,) [rad]."""
        ...

    @property
    def q_max(self) -> np.ndarray:
        """Upper joint limits, (m,) [rad]."""
        ...

    @property
    def m(self) -> int: ...

    @property
    def d(self) -> int:
        """Cartesian dimensions of positions, Jacobian rows and normals: 2 for a planar
        arm, 3 for a spatial one."""
        ...

    @property
    def Kp(self) -> np.ndarray | None:
        """Diagonal of the joint stiffness K_p its impedance controller runs with (Eq. 1),
        (m,) [N·m/rad]; None when the arm does not say."""
        ...

    @property
    def Kd(self) -> np.ndarray | None:
        """Diagonal of the joint damping K_d (Eq. 1), (m,) [N·m·s/rad]; None likewise."""
        ...

    def fk(self, q: np.ndarray) -> np.ndarray: ...

    def jacobian_ee(self, q: np.ndarray) -> np.ndarray: ...

    def point_jacobians(
        self, q: np.ndarray, links: np.ndarray, points: np.ndarray
    ) -> np.ndarray: ...

    def mass_matrix(self, q: np.ndarray) -> np.ndarray: ...

    def coriolis(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray: ...

    def mass_and_coriolis(
        self, q: np.ndarray, qdot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class Contacts:
    """The taxels reporting contact at one control tick (n of them, possibly 0).

    Attributes:
        link: index of the link carrying each taxel, shape (n,), int.
        point: taxel position on the arm surface in world coordinates, shape (n, d) [m]
            (d = 2 for a planar arm, 3 for a spatial one).
        normal: unit normal n̂ of the arm surface at the taxel, pointing out of the arm into
            the object, shape (n, d). The force on the arm is ``-force * normal``.
        force: measured normal force magnitude f ≥ 0, shape (n,) [N].
        taxel: index of each taxel in its skin, shape (n,), int; None where the maker of
            the contacts has no skin (a controller's own tests). Controllers never read it:
            it is where the testbed's records say a force was measured.
    """

    link: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    taxel: np.ndarray | None = None

    @staticmethod
    def empty(d: int = 2) -> Contacts:
        """No contact, for an arm of d Cartesian dimensions (the planar testbed's 2 unless
        told: the controllers read n = 0 contacts of any d the same way)."""
        return Contacts(
            link=np.zeros(0, dtype=int),
            point=np.zeros((0, d)),
            normal=np.zeros((0, d)),
            force=np.zeros(0),
        )

    def __len__(self) -> int:
        return int(self.force.size)


@dataclass(frozen=True)
class Observation:
    """What the controller sees at a control tick.

    Attributes:
        t: time since the trial started [s].
        q: joint angles, shape (m,) [rad].
        qdot: joint rates, shape (m,) [rad/s].
        q_eq: current equilibrium angles of the impedance controller, shape (m,) [rad].
        x_ee: end-effector position, shape (d,) [m].
        goal: goal position, shape (d,) [m].
        contacts: taxels above the noise threshold.
    """

    t: float
    q: np.ndarray
    qdot: np.ndarray
    q_eq: np.ndarray
    x_ee: np.ndarray
    goal: np.ndarray
    contacts: Contacts = field(default_factory=Contacts.empty)


@dataclass(frozen=True)
class Command:
    """A controller's answer to one observation.

    Attributes:
        dq_eq: change of equilibrium angles Δq_eq[0] to apply now, shape (m,) [rad],
            applied whether or not ``solved``: when False it is the controller's fallback,
            all zeros for the quasistatic MPCs (they hold q_eq), q_eq moved toward q for
            dynamic MPC (:func:`controllers.elastic.toward_q`).
        build_time: time spent preparing the problem data [s].
        solve_time: time spent in the solver [s].
        solved: False when no QP was solved and ``dq_eq`` is the controller's fallback.
        status: ``"solved"`` when the controller's problem was solved as designed, else
            what it did and why, for the trial record (the testbed counts every issued
            command's status other than ``"solved"``: ``TrialRecord.step_statuses``, the
            ``step_statuses`` column). Dynamic MPC's are ``"<action>:<kind>"``, the kind
            from :func:`controllers.elastic.diagnose` (``"held:impulse+box"``); the
            quasistatic MPCs' are their solver's status (``"DAQP_INFEASIBLE"``).
        issued: False on a tick where the controller sends no new command and holds its last
            one (a controller slower than the tick); the stuck rule samples only issued
            commands, as the original campaign's monitor did.
    """

    dq_eq: np.ndarray
    build_time: float = 0.0
    solve_time: float = 0.0
    solved: bool = True
    status: str = "solved"
    issued: bool = True


class Controller(ABC):
    """Base class of every controller.

    Subclasses are built from their parameters, the arm model, the task's force threshold
    f_thr [N] and the control period dt [s]; :meth:`reset` is called at the start of every
    trial, :meth:`step` at every control tick.
    """

    #: Name used in configuration and in the results dataset.
    name: str = "controller"

    def __init__(self, arm: ArmModel, f_threshold: float, dt: float) -> None:
        self.arm = arm
        self.f_threshold = float(f_threshold)
        self.dt = float(dt)

    def reset(self) -> None:  # noqa: B027 - most controllers hold no state between trials
        """Forget anything remembered from a previous trial."""

    @abstractmethod
    def step(self, obs: Observation) -> Command:
        """Return the change of equilibrium angles for this tick."""

    @staticmethod
    def waypoint(x_ee: np.ndarray, goal: np.ndarray, size: float) -> np.ndarray:
        """Δx_des: a step of at most ``size`` [m] from x_ee toward the goal, shape (d,).

        The whole remaining vector when it is shorter than ``size`` (paper §3.4).
        """
        return waypoint_step(np.asarray(x_ee, dtype=float), np.asarray(goal, dtype=float),
                             float(size))


@numba.njit(cache=True)
def waypoint_step(x_ee: np.ndarray, goal: np.ndarray, size: float) -> np.ndarray:
    """:meth:`Controller.waypoint` as a kernel, callable from the controllers' kernels.

    The distance is hypot folded over the d components, hypot(hypot(|e_0|, e_1), e_2):
    for d = 2 exactly the planar hypot(e_0, e_1) the stored trials were made with
    (hypot ignores signs), and overflow-safe like it for any d."""
    err = goal - x_ee
    dist = abs(err[0])
    for a in range(1, err.size):
        dist = np.hypot(dist, err[a])
    if dist <= size or dist == 0.0:
        return err
    return err * (size / dist)
