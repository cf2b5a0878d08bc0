# The HIL testbed layout (spec §8; thesis §3.2, Fig. 3.4-3.6; docs/bridge.md
# "Frames"). Two FANUC M-20iD/25: robot A carries the gripper and the
# camera and plays the simulated end-effector; robot B carries the target
# mock-up and plays the tumbling target.
#
# Each transform is {xyz: [m, m, m], rpy_deg: [roll, pitch, yaw]} with
# R = Rz(yaw)·Ry(pitch)·Rx(roll). "Inertial" is the simulation's inertial
# frame (spec §1: origin at the spacecraft base's initial CoM, z up).
# MEASURE THESE ON THE REAL TESTBED before streaming to real controllers:
# the values below place the simulated workspace of the `reach` scenario
# (EE from (0, 0, 2.7) to the target near (1, 0, 1)) inside both robots'
# reach, with robot B facing robot A 2.4 m away.
robot_model: m20id25.yaml        # relative to this file

# Mode 1 (eq. 4.18-4.21): robot bases fixed in the inertial frame.
robot_a_base: {xyz: [-0.3, 0, 0.6], rpy_deg: [0, 0, 0]}     # T_A
robot_b_base: {xyz: [2.4, 0, 0.6], rpy_deg: [0, 0, 180]}    # T_B
# Mode 2 (eq. 4.22-4.23): the spacecraft base seen from each robot, constant.
# These equal T_A^-1 and T_B^-1, so both modes agree while the base is at
# its initial pose.
robot_a_from_spacecraft: {xyz: [0.3, 0, -0.6], rpy_deg: [0, 0, 0]}       # ^A T_S
robot_b_from_spacecraft: {xyz: [2.4, 0, -0.6], rpy_deg: [0, 0, 180]}     # ^B T_S

# Flange -> the frame that plays the simulated EE (gripper grasp point,
# 0.15 m ahead of the flange, same axes).
robot_a_tool: {xyz: [0, 0, 0.15], rpy_deg: [0, 0, 0]}
# Flange -> the target frame on the mock-up (0.2 m out; its z axis faces
# back toward robot B, as the simulated target's z faces away from the chaser).
robot_b_tool: {xyz: [0, 0, 0.2], rpy_deg: [0, 180, 0]}
# The camera frame in the simulated EE frame (eye-in-hand), for camera-frame
# target estimates (mission target_frame: camera).
camera_in_ee: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}

# Velocity/acceleration/jerk limits: a real mission reads them from each
# controller (Stream Motion limit request, testbed.md) and plans and checks
# every command against them less this margin (>= 0.05, testbed.md "5 % or
# more"). The robot file's limits (m20id25.yaml; acceleration and jerk are
# placeholders there) are used only by --dry-run, which talks to no controller.
safety_margin: 0.05

# Rest positions (degrees, URDF convention: J3 absolute). Only a dry run
# uses them as the "live" position; a real run reads the controller's.
robot_a_home_deg: [0, 0, 0, 0, -45, 0]
robot_b_home_deg: [0, 0, 0, 0, -45, 0]

# Cartesian limits, checked on every planned sample of both robots before
# anything streams (docs/bridge.md "Workspace"; MEASURE THESE ON THE REAL
# TESTBED too). keep_out: axis-aligned boxes in the inertial frame that no
# elbow, wrist, flange or tool point of either robot may enter, each
# {name, min: [x, y, z], max: [x, y, z]} in m. min_separation_m: the
# smallest distance allowed between robot A's and robot B's elbow, wrist
# and flange points (the tool points are meant to meet: that is the
# capture). The robot bases stand on 0.6 m pedestals; the floor box keeps
# every point 5 cm above the floor.
keep_out:
  - {name: floor, min: [-10, -10, -10], max: [10, 10, 0.05]}
min_separation_m: 0.05
