# @package world.arm
# A 7-DoF spatial arm in the manner of DARCI's Meka A2 right arm (paper §4.2, §7): shoulder
# 3 joints, elbow 1, forearm twist 1, wrist 2. Where the numbers come from (HRL's DARCI code,
# gt-ros-pkg/hrl-haptic-manip, branch master unless noted):
# - kinematics: hrl_dynamic_mpc/src/darci_arm_kinematics.py:117-137 (KDL chain of the right
#   arm; the real joints turn about the negated KDL axes, :87-115, hence the minus signs);
#   the forearm twist sits at the elbow, as in Meka's dynamic model, so the forearm's mass
#   turns with it; wrist to tip 0.17 m (indigo-devel's wrist stub, :67);
# - masses: Meka's nominal values in hrl_dynamic_mpc/matlab_files/robot/
#   mdl_right_darci_no_motors.m:58-64; CoM distances along the upper arm and forearm and
#   their inertias from the same file (:67-84, lateral offsets under 1 cm dropped); the
#   other links' CoMs at their midpoints and inertias those of uniform cylinders (spheres
#   for the elbow and wrist) of the link's mass and the arm's radius;
# - joint limits: darci_arm_kinematics.py:56-58 (right arm);
# - radius 0.05 m: half the forearm sleeve's width (hrl_dynamic_mpc/meshes/Darci_Forearmor.stl
#   bounding box, 0.10 m); the paper gives none;
# - start pose: the lab's "forward facing" pose of the left arm (indigo-devel,
#   hrl_dynamic_mpc/src/hrl_dynamic_mpc/robot_manager.py:1270) mirrored to the right arm
#   (joints about x and z change sign);
# - Kp, Kd: the paper's §4.2 values, shoulder to wrist;
# - tau_max: not in the paper: our choice, about half of what the gains command at a 1 rad
#   error (dynamic MPC's Eq. 36 limit in §7.2; conf/controller/dynamic_mpc_darci.yaml);
# - base height 0.45 m above the world's ground plane: our choice, so that the paper's
#   goals 5-30 cm above the ground (§7.3) lie in the lower front of the workspace.
defaults:
  - /schema/arm/spatial
  - _self_

kind: spatial   # the world kind (worlds/registry.py)
name: darci
joint_axes: [-y, -x, -z, -y, -z, -y, -x]
joint_offsets:
  - [0.0, 0.0, 0.0]
  - [0.0, -0.18465, 0.0]
  - [0.0, -0.03175, 0.0]
  - [0.00502, 0.0, -0.27857]
  - [0.0, 0.0, 0.0]
  - [0.0, 0.0, -0.27747]
  - [0.0, 0.0, 0.0]
tip_offset: [0.0, 0.0, -0.17]
masses: [1.9872, 0.5575, 2.220, 0.22, 1.7, 0.212, 0.084]
com:
  - [0.0, -0.092325, 0.0]
  - [0.0, -0.015875, 0.0]
  - [0.0, 0.0, -0.0877]
  - [0.0, 0.0, 0.0]
  - [0.0, 0.0, -0.1385]
  - [0.0, 0.0, 0.0]
  - [0.0, 0.0, -0.085]
inertia:
  - [0.0069, 0.00248, 0.0069]
  - [0.000395, 0.000697, 0.000395]
  - [0.0295, 0.0298, 0.00244]
  - [0.00022, 0.00022, 0.00022]
  - [0.0313, 0.0314, 0.00121]
  - [0.000212, 0.000212, 0.000212]
  - [0.000236, 0.000236, 0.000067]
radius: 0.05
q_min_deg: [-80.0, -25.0, -85.0, 0.0, -20.0, -60.0, -60.0]
q_max_deg: [200.0, 150.0, 85.0, 133.0, 195.0, 60.0, 60.0]
q0_deg: [-30.78, 13.28, 7.45, 104.51, -9.05, 22.48, -10.93]
Kp: [43.0, 43.0, 43.0, 43.0, 2.6, 3.4, 3.4]
Kd: [2.6, 4.3, 0.64, 0.64, 0.064, 0.090, 0.090]
base_xyz: [0.0, 0.0, 0.45]
gravity: 9.81
gravity_model_scale: 1.0
tau_max: [20.0, 20.0, 20.0, 20.0, 1.5, 1.5, 1.5]  # [N·m] Eq. 36
# The parts the posts name (conf/space/post_*.yaml, multicontact_*.yaml): links 0 and 1 are
# the shoulder's offsets, 3 and 5 the elbow's and the wrist's joints (no body).
parts:
  upper_arm: 2
  forearm: 4
  hand: 6
