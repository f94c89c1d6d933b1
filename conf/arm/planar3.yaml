# @package world.arm
# The paper's planar 3-link arm (§6; Jain et al. 2013): link lengths, masses, inertias,
# joint limits, start pose and impedance gains. Its numbers are written once, as the
# defaults of worlds/params.py:ArmParams; override any of them as world.arm.<key>=...
defaults:
  - planar_schema
  - _self_
