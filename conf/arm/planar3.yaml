# @package world.arm
# The paper's planar 3-link arm (§6; Jain et al. 2013): link lengths, masses, inertias,
# joint limits, start pose and impedance gains. Its numbers are written once, as the
# defaults of worlds/planar/params.py:ArmParams; override any of them as world.arm.<key>=...
defaults:
  - /schema/arm/planar
  - _self_

kind: planar   # the world kind (worlds/registry.py)
