"""The planar world kind (paper §6): a serial planar arm among vertical capsules in the plane.

Its modules: the arm model (:mod:`~worlds.planar.arm`) and its schema
(:mod:`~worlds.planar.params`), the seeded clutter and goals (:mod:`~worlds.planar.clutter`),
the PyBullet scene (:mod:`~worlds.planar.scene`), the skin (:mod:`~worlds.planar.taxels`), the
trial (:mod:`~worlds.planar.trial`), its picture and animation (:mod:`~worlds.planar.picture`,
:mod:`~worlds.planar.animation`), the feasibility reference (:mod:`~worlds.planar.feasibility`)
and the kind itself, as the registry holds it (:mod:`~worlds.planar.kind`).
"""
