# A baseline that ignores contact (controllers/naive.py): a damped-least-squares Jacobian
# step of the equilibrium angles toward a waypoint. It shows what ignoring the skin costs.
name: naive
params:
  speed: 0.05     # end-effector speed asked for; waypoint = speed * dt ahead [m/s]
  damping: 0.05   # damping lambda of the least-squares step [m]
  dq_max: 0.1     # bound on each component of dq_eq per control tick [rad]
