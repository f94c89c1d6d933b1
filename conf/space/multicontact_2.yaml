# @package world.space
# Paper §8.2.2, multi-contact test 2 (Fig. 21): in contact with two posts on the right of
# the forearm, reaching right between them: the goal lies beyond the gap between the posts
# (6 cm between surfaces, ± 2 cm with the perturbations: narrower than the arm's 10 cm), so
# the forearm must pass it. (With 8 cm every trial squeezed through the foam covers.)
name: multicontact_2
kind: posts
posts:
  - [forearm, 0.25, -1, 0.0, 0.0]   # right side, touching
  - [forearm, 0.25, -1, 0.0, 0.12]  # 12 cm further along the forearm's heading (centres)
goal_offset: [-0.30, -0.30, 0.0]   # beyond the gap's middle: 30 cm back, 30 cm right
start_jitter_deg: 1.0
post_jitter: 0.01
