# Quasistatic MPC (Jain et al. 2013) as the lab ran it for Table 1: the QP of quasistatic_mpc
# (docs/design.md §2) inside the lab's loop; controllers/quasistatic_paper.py, docs/quasistatic_original.md.
# Every parameter, its default (the lab's value), unit and source line in the lab's code
# (hrl-haptic-manip, branch mpc_quasi-static_three_link_tests at 5436e2e) is
# controllers/quasistatic_paper.py's QuasistaticMPCPaperParams, the
# `quasistatic_mpc_paper_schema` below; this file holds only what differs from it.
defaults:
  - quasistatic_mpc_paper_schema
  - _self_
name: quasistatic_mpc_paper
params:
  Kp: ${world.arm.Kp}     # K_j = K_p diagonal, joint stiffness [N·m/rad]: the simulated arm's (three_link_planar_common.py:26 b_jt_kp; docs/design.md §1)
