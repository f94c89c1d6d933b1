"""The spatial world kind (paper §7–§8): a serial arm of revolute joints in a 3-D world.

Its modules: the arm's description (:mod:`~worlds.spatial.params`), its URDF
(:mod:`~worlds.spatial.urdf`) and model (:mod:`~worlds.spatial.arm`), the PyBullet scene
(:mod:`~worlds.spatial.scene`), the skin (:mod:`~worlds.spatial.skin`), the trial
(:mod:`~worlds.spatial.trial`), its picture (:mod:`~worlds.spatial.picture`), the 3-D worlds
it reaches through, one module each (:mod:`~worlds.spatial.foliage`,
:mod:`~worlds.spatial.posts`, registered in :mod:`~worlds.spatial.spaces`), and the kind
itself, as the registry holds it (:mod:`~worlds.spatial.kind`).
"""
