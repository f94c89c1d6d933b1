# @package world.space
# Paper §8.1, reaching left to right past one foam-covered post (Fig. 17a): the post stands
# on the right of the forearm's middle, 2 cm from it, and the goal is 30 cm to the right
# of the hand (left = +y, the paper's frame). A seed perturbs the start pose (±2° per joint)
# and the post's place along the forearm (±3 cm).
name: post_left_to_right
kind: posts
posts:
  - [forearm, 0.6, -1, 0.02, 0.0]   # [part or link, along, side, gap [m], ahead [m]]
goal_offset: [0.0, -0.30, 0.0]
start_jitter_deg: 2.0
post_jitter: 0.03
