# @package world.space
# The paper's §7.1 foliage in simulation: fixed trunks and spring-held leaves over a ground
# plane, seeded per trial; goals uniform over a forward sector, 5-30 cm above the ground
# (§7.3). Its numbers are written once, as the defaults of worlds/spatial/params.py:
# SpaceParams; override any of them as world.space.<key>=... (unused by planar arms).
name: foliage
kind: foliage
