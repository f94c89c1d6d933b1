# @package world.space
# Paper §8.2.1, multi-contact test 1 (Fig. 19): the arm starts in contact at the tip of the
# hand on its left and mid-forearm on its right, and reaches left (goal 30 cm to the left).
name: multicontact_1
kind: posts
posts:
  - [hand, 1.0, 1, 0.0, 0.0]      # the hand's tip, left side, touching
  - [forearm, 0.5, -1, 0.0, 0.0]  # mid-forearm, right side, touching
goal_offset: [0.0, 0.30, 0.0]
start_jitter_deg: 1.0
post_jitter: 0.01
