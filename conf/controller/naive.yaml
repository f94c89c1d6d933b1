# A baseline that ignores contact (controllers/naive.py): a damped-least-squares Jacobian
# step of the equilibrium angles toward a waypoint. It shows what ignoring the skin costs.
# Its parameters and defaults are controllers/naive.py's NaiveParams, the `naive_schema`
# below; this file holds only what differs from it (nothing).
defaults:
  - naive_schema
  - _self_
name: naive
