"""Controllers by name: ``make_controller("dynamic_mpc", {"alpha": 200.0}, arm, 5.0, 0.01)``.

:data:`CONTROLLERS` maps a configuration name (``conf/controller/<name>.yaml``) to the
controller class and its parameter dataclass. Every controller class takes
``(arm, f_threshold, dt, params)``; adding one is one line here.

:data:`SCHEMAS` holds, per controller, the configuration schema made from its parameter
dataclass by :func:`param_schema` (the same fields and defaults, every field typed ``Any``),
which :func:`campaign.config.register_controller_schemas` registers as the ``controller``
group's ``<kind>_schema``: the dataclass is the one home of every default, and
``conf/controller/*.yaml`` hold only what differs from it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from clutterbench.errors import ConfigError
from clutterbench.keys import nearest_hint
from controllers.base import ArmModel, Contacts, Controller, Observation
from controllers.dynamic_mpc import DynamicMPC, DynamicMPCParams
from controllers.naive import NaiveController, NaiveParams
from controllers.params import PREFIX
from controllers.perturbed import Perturbed
from controllers.qp import solve_hinge_qp
from controllers.quasistatic_mpc import QuasistaticMPC, QuasistaticMPCParams
from controllers.quasistatic_paper import QuasistaticMPCPaper, QuasistaticMPCPaperParams

__all__ = ["CONTROLLERS", "SCHEMAS", "compile_kernels", "make_controller", "make_params",
           "param_schema"]

#: name -> (controller class, parameter dataclass)
#: (Each class is called as ``cls(arm, f_threshold, dt, params)``.)
CONTROLLERS: dict[str, tuple[Callable[..., Controller], type]] = {
    "dynamic_mpc": (DynamicMPC, DynamicMPCParams),
    "quasistatic_mpc": (QuasistaticMPC, QuasistaticMPCParams),
    "quasistatic_mpc_paper": (QuasistaticMPCPaper, QuasistaticMPCPaperParams),
    "naive": (NaiveController, NaiveParams),
}


def param_schema(cls: type) -> type:
    """The configuration schema of parameter dataclass ``cls``: a plain dataclass
    ``<cls>Schema`` (in this module, so that a config holding it pickles) with the same
    fields in the same order and the same defaults, each typed ``Any``.

    Not ``cls`` itself: OmegaConf would check its types as the config is composed, and a
    typed list field (``Kp: list[float] | None``) cannot take the ``${world.arm.Kp}`` link
    there, since OmegaConf resolves an interpolation merged into a typed list in the context
    of the config being merged; and it would also call ``cls.__post_init__``. The schema
    gives the composed config its keys and defaults; types and ranges stay the dataclass's
    own check (:func:`make_params`), so every bad value is refused in the same words.
    """
    specs: list[tuple[str, Any, Any]] = []
    for f in dataclasses.fields(cls):
        if f.default_factory is not dataclasses.MISSING:
            default = dataclasses.field(default_factory=f.default_factory)
        else:
            default = dataclasses.field(default=f.default)
        specs.append((f.name, Any, default))
    name = f"{cls.__name__}Schema"
    schema = dataclasses.make_dataclass(name, specs)
    schema.__module__, schema.__qualname__ = __name__, name
    schema.__doc__ = (f"The configuration schema of :class:`{cls.__module__}.{cls.__name__}` "
                      "(:func:`param_schema`): its fields and defaults, typed Any.")
    globals()[name] = schema
    return schema


#: name -> the configuration schema of its parameter dataclass (:func:`param_schema`)
SCHEMAS: dict[str, type] = {name: param_schema(cls) for name, (_, cls) in CONTROLLERS.items()}


def make_params(name: str, params: dict[str, Any] | None = None) -> Any:
    """The parameter dataclass of controller ``name`` with ``params`` overriding defaults.

    Raises:
        ConfigError: ``controller.name`` for an unknown controller,
            ``controller.params.<key>`` for an unknown key or an invalid value.
    """
    if name not in CONTROLLERS:
        raise ConfigError("controller.name", name,
                          f"unknown controller; choose one of {sorted(CONTROLLERS)}")
    cls = CONTROLLERS[name][1]
    known = {f.name for f in dataclasses.fields(cls)}
    params = dict(params or {})
    for key, value in params.items():
        if key not in known:
            raise ConfigError(f"{PREFIX}.{key}", value, f"not a parameter of {name}"
                              + nearest_hint(key, sorted(known), f"{PREFIX}."))
    try:
        return cls(**params)
    except TypeError as err:  # parameter classes without their own checks
        raise ConfigError(f"{PREFIX}", params, f"invalid parameters for {name}: {err}") from err


def make_controller(name: str, params: dict[str, Any] | None, arm: ArmModel,
                    f_threshold: float, dt: float) -> Controller:
    """Build controller ``name`` with ``params`` (a plain dict, e.g. from Hydra).

    Args:
        name: a key of :data:`CONTROLLERS`.
        params: parameter overrides; missing keys keep their defaults.
        arm: the arm model.
        f_threshold: the task's force threshold f_thr [N].
        dt: control period [s].

    Raises:
        ConfigError: naming the offending key (see :func:`make_params`), also for
            f_threshold or dt not positive.
    """
    if not f_threshold > 0:
        raise ConfigError("task.f_threshold", f_threshold, "must be positive [N]")
    if not dt > 0:
        raise ConfigError("controller.dt", dt, "must be positive [s]")
    p = make_params(name, params)  # raises for unknown names first
    controller = CONTROLLERS[name][0](arm, f_threshold, dt, p)
    eps = getattr(p, "perturb", None)
    return controller if eps is None else Perturbed(controller, eps)


def compile_kernels(arm: ArmModel) -> None:
    """Step every controller once with 0, 2 and 40 contacts (dense and sparse piqp paths),
    so that every ``numba`` kernel is compiled, or loaded from numba's on-disk cache.

    The first call on a machine compiles (~30 s, once); later processes load the cache in
    well under a second. Call it in a parent process before starting many workers, so that
    they do not all compile at once. The observations are synthetic: contacts on the end
    effector, pushing along +y, in the arm's d Cartesian dimensions (planar or spatial).
    """
    q = 0.5 * (np.asarray(arm.q_min) + np.asarray(arm.q_max))
    x_ee = np.asarray(arm.fk(q), dtype=float)
    y = np.eye(x_ee.size)[1]  # the unit normal +y, (d,)
    for n in (0, 2, 40):
        contacts = Contacts(link=np.full(n, arm.m - 1), point=np.tile(x_ee, (n, 1)),
                            normal=np.tile(y, (n, 1)), force=np.full(n, 10.0))
        obs = Observation(t=0.0, q=q, qdot=np.zeros(arm.m), q_eq=q, x_ee=x_ee,
                          goal=x_ee + 0.1, contacts=contacts)
        for name in CONTROLLERS:
            make_controller(name, None, arm, 5.0, 0.01).step(obs)
    # Without the presolve the 40-contact problem is large enough for piqp's sparse path.
    dyn = make_controller("dynamic_mpc", None, arm, 5.0, 0.01)
    assert isinstance(dyn, DynamicMPC)
    solve_hinge_qp(dyn.build(obs)[0], presolve=False)

