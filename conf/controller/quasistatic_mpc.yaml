# Quasistatic MPC (Jain et al. 2013), the paper's baseline; controllers/quasistatic_mpc.py.
# Every parameter, its default, unit and meaning is controllers/quasistatic_mpc.py's
# QuasistaticMPCParams, the `quasistatic_mpc_schema` below (the values of the original code,
# docs/design.md §2); this file holds only what differs from it.
defaults:
  - quasistatic_mpc_schema
  - _self_
name: quasistatic_mpc
params:
  # Kp is the simulated arm's (world.arm), named here so that the trial key records it; a
  # controller.params value other than the arm's is refused.
  Kp: ${world.arm.Kp}     # K_j = K_p diagonal, joint stiffness of the impedance controller [N·m/rad]
