# @package world.space
# Paper §8.1, reaching right to left past one foam-covered post (Fig. 17b): the mirror of
# post_left_to_right.yaml (post on the left of the forearm, goal 30 cm to the left).
name: post_right_to_left
kind: posts
posts:
  - [forearm, 0.6, 1, 0.02, 0.0]
goal_offset: [0.0, 0.30, 0.0]
start_jitter_deg: 2.0
post_jitter: 0.03
