# @package world.arm
# KUKA LBR iiwa 14 R820 (7 revolute joints), from the URDF that pybullet_data ships
# (kuka_iiwa/model.urdf: kinematics, masses, inertias, joint limits and effort limits; the
# file's own notes credit the AASS Research Center, Örebro). What the file does not say is
# ours:
# - base: on the world's ground plane at the origin, as DARCI's shoulder is (conf/arm/
#   darci.yaml), so the same foliage (conf/space/foliage.yaml) lies in front of it;
# - start pose: the upper arm forward and the elbow bent, the hand 0.24 m above the
#   ground, in front of the arm and to its right, as DARCI's is;
# - Kp, Kd: DARCI's §4.2 gains scaled by the arms' mass ratio (17.5 kg against 7 kg,
#   ×2.5): a compliant arm in the manner of the paper's, not KUKA's own impedance mode;
# - tau_max: half of Kp (a 0.5 rad error's torque), as DARCI's config chose about half of
#   what its gains command at 1 rad; far under the file's 300 N·m efforts;
# - radius 0.065 m: the iiwa's links are about 13 cm across;
# - tip: 4.5 cm beyond joint 7's origin, the flange (the file's link 7 ends there; our
#   reading of its mesh, no hand).
defaults:
  - /schema/arm/urdf
  - _self_

kind: urdf
name: iiwa
urdf: kuka_iiwa/model.urdf
tip_offset: [0.0, 0.0, 0.045]
base_xyz: [0.0, 0.0, 0.0]
radius: 0.065
q0_deg: [-20.0, 50.0, 0.0, -90.0, 0.0, 40.0, 0.0]
Kp: [108.0, 108.0, 108.0, 108.0, 6.5, 8.5, 8.5]
Kd: [6.5, 10.8, 1.6, 1.6, 0.16, 0.23, 0.23]
tau_max: [54.0, 54.0, 54.0, 54.0, 3.2, 4.2, 4.2]
# The parts the posts name (conf/space/post_*.yaml, multicontact_*.yaml), by the file's
# joints: link i turns about joint i+1 (lbr_iiwa_joint_1 ... 7). Link 0 is the column up to
# the shoulder; the upper arm runs from the shoulder (joint 2) to the elbow (joint 4), the
# forearm from the elbow to the wrist (joint 6), each with a twist joint between; the hand
# from the wrist to the flange.
parts:
  upper_arm: [1, 2]
  forearm: [3, 4]
  hand: [5, 6]
