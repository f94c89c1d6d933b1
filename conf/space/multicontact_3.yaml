# @package world.space
# Paper §8.2.3, multi-contact test 3 (Fig. 23): in contact near the wrist (left side) and
# reaching straight ahead to a goal beyond two posts whose gap is narrower than the arm
# (surfaces 1 cm inside the arm's 10 cm width on each side: an 8 cm gap).
name: multicontact_3
kind: posts
posts:
  - [forearm, 1.0, 1, 0.0, 0.0]   # at the wrist, left side, touching
  - [hand, 1.0, 1, -0.01, 0.10]   # 10 cm ahead of the hand's tip, left
  - [hand, 1.0, -1, -0.01, 0.10]  # and right
goal_offset: [0.25, 0.0, 0.0]
start_jitter_deg: 1.0
post_jitter: 0.01
