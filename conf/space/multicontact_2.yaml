# @package world.space
# Paper §8.2.2, multi-contact test 2 (Fig. 21): in contact with two posts on the right of
# the forearm, reaching right between them: the goal lies beyond the gap between the posts
# (8 cm between surfaces, narrower than the arm's 10 cm), so the forearm must pass it.
name: multicontact_2
kind: posts
posts:
  - [4, 0.25, -1, 0.0, 0.0]   # forearm, right side, touching
  - [4, 0.25, -1, 0.0, 0.14]  # 14 cm further along the forearm's heading (centres)
goal_offset: [-0.29, -0.30, 0.0]   # beyond the gap's middle: 29 cm back, 30 cm right
start_jitter_deg: 1.0
post_jitter: 0.01
