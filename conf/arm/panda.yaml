# @package world.arm
# Franka Emika Panda (7 revolute joints; its two finger joints held fixed and the hand and
# fingers merged into link 7), from the URDF that pybullet_data ships
# (franka_panda/panda.urdf: kinematics, masses, inertias, joint limits, efforts 87 / 12
# N·m). What the file does not say is ours:
# - base: on the ground plane at the origin, like DARCI's shoulder (conf/arm/darci.yaml);
# - tip: the file's grasp target (panda_grasptarget, 0.212 m beyond link 7's origin);
# - start pose: the elbow up and the hand forward and to the right, over the foliage;
# - Kp, Kd: DARCI's §4.2 gains scaled by the mass ratio (18 kg against 7 kg, ×2.5);
# - tau_max: half of Kp, within the file's efforts (87 N·m shoulder and elbow, 12 N·m
#   wrist);
# - radius 0.06 m: the Panda's links are about 12 cm across.
defaults:
  - /schema/arm/urdf
  - _self_

kind: urdf
name: panda
urdf: franka_panda/panda.urdf
fixed_joints: [panda_finger_joint1, panda_finger_joint2]
tip_link: panda_grasptarget
base_xyz: [0.0, 0.0, 0.0]
radius: 0.06
q0_deg: [-25.0, 20.0, 0.0, -120.0, 0.0, 140.0, 45.0]
Kp: [108.0, 108.0, 108.0, 108.0, 6.5, 8.5, 8.5]
Kd: [6.5, 10.8, 1.6, 1.6, 0.16, 0.23, 0.23]
tau_max: [54.0, 54.0, 54.0, 54.0, 3.2, 4.2, 4.2]
# The parts the posts name (conf/space/post_*.yaml, multicontact_*.yaml), by the file's
# joints: link i turns about panda_joint(i+1). The upper arm runs from the shoulder (joint 2)
# to the elbow (joint 4), link 2 its 8 cm offset; the forearm from the elbow to the wrist
# (joint 6; link 4 has no body, joints 5 and 6 share an origin); the hand from the wrist
# through joint 7 to the grasp target.
parts:
  upper_arm: [1, 2]
  forearm: [3, 4]
  hand: [5, 6]
