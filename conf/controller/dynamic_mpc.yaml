# Dynamic MPC (Killpack, Kapusta, Kemp 2016, §3.4, Eqs. 26-35); controllers/dynamic_mpc.py.
# Every parameter, its default, unit, equation and source is controllers/dynamic_mpc.py's
# DynamicMPCParams, the `dynamic_mpc_schema` below (the original simulation values,
# docs/design.md §3, with dq_max = 0.1 rad, docs/design.md §7); this file holds only what
# differs from it. `clutter-campaign --cfg job controller=dynamic_mpc` shows them all.
defaults:
  - dynamic_mpc_schema
  - _self_
name: dynamic_mpc
params:
  # Kp, Kd are the simulated arm's (world.arm), named here so that the trial key records the
  # model's gains; a controller.params value other than the arm's is refused.
  Kp: ${world.arm.Kp}     # K_p diagonal, joint stiffness of the impedance controller, Eq. 1 [N·m/rad]
  Kd: ${world.arm.Kd}     # K_d diagonal, joint damping of the impedance controller, Eq. 1 [N·m·s/rad]
