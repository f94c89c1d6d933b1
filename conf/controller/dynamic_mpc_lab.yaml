# Dynamic MPC as the lab's code ran it for Table 1 (docs/results.md, "The rare-force gap"):
# the QP of dynamic_mpc (Eqs. 26-35) with the force rows of the lab's controller and its
# Δq_max. Sources: hrl-haptic-manip, branch mpc_dynamic_three_link_tests at 009af04;
#   CTRL = sandbox_marc_darpa_m3/src/haptic_controllers/three_link_mpc_lin_dyn/
#   basic_test_mpc_with_dynamics.py, CVX = the same folder's cvxgen_solver.description,
#   RUN = the same folder's run_multiple_trials.py.
defaults:
  - dynamic_mpc
  - _self_
name: dynamic_mpc_lab
kind: dynamic_mpc
params:
  force_margin: 1.0   # diff = f_thresh - f - 1: Eq. 27's hinge starts 1 N below f_thr [N] (CTRL:637)
  force_scale: 100.0  # each contact's rows scaled 1/(100·|diff|), 1 when |diff| < 0.01 [1/N] (CTRL:648-652; CVX:66)
  dq_max: 94.0        # u_max_nom = x[5] = 94.0: no effective bound on |Δq_eq[k]| [rad] (RUN:219)
