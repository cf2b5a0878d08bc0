# ffsm6: 6-DOF free-floating space manipulator, spec §2.1 (dissertation
# Table 5.3, §5.3/§5.4). Format: docs/physics.md.
#
# Geometry (spec §2): link i lies along its own z axis, CoM at mid-length,
# joint i at its proximal end (= distal end of link i-1; joint 1 at the
# centre of the base's top face). Home (all q = 0) = arm straight up +z.
# EE = distal end of link 6, at (0, 0, 0.375 + 2.35) = (0, 0, 2.725) at home;
# the dissertation quotes 2.675 m, a 0.05 m difference spec §2.1 accepts.
# Torque limits: J1-J3 6 N·m, J4-J6 3 N·m (the §5.3 text; Table 5.4 swaps
# them, spec §2.1 takes the text).
# Joint axes at home: J1 yaw (z), J2 shoulder pitch (y), J3 elbow pitch (y),
# J4 forearm roll (z), J5 and J6 wrist pitches (y). The dissertation's text
# gives no axes (only its Fig. 5.15); with this chain every final pose it
# reports (Table 5.5, §6.2.1) is reachable (docs/model.md, `freefloat
# reachability`). ffsm6-roll-wrist is the same arm with J6 rolling about z.
name: ffsm6
# The pitching wrist's light link 6 swings its CoM round J6: at the default
# preset's 8 substeps the accuracy study's worst joint error is 0.022 rad
# (target 0.02); 10 substeps give 0.014 rad / 2.8 mm (docs/physics.md, §3).
default_substeps: 10
base:
  mass: 1700                       # kg
  size: 0.75                       # m, cube edge
  inertia: [1434, 1434, 1434]      # kg·m², diag about the CoM
links:
  - {name: link1, mass: 5,  length: 0.25, inertia: [0.0292, 0.0292, 0.0063], joint: revolute, axis: [0, 0, 1], torque_limit: 6}
  - {name: link2, mass: 5,  length: 0.20, inertia: [0.0292, 0.0292, 0.0063], joint: revolute, axis: [0, 1, 0], torque_limit: 6}
  - {name: link3, mass: 50, length: 0.75, inertia: [26.1, 26.1, 0.0625],     joint: revolute, axis: [0, 1, 0], torque_limit: 6}
  - {name: link4, mass: 10, length: 0.20, inertia: [0.215, 0.215, 0.0125],   joint: revolute, axis: [0, 0, 1], torque_limit: 3}
  - {name: link5, mass: 50, length: 0.75, inertia: [26.1, 26.1, 0.0625],     joint: revolute, axis: [0, 1, 0], torque_limit: 3}
  - {name: link6, mass: 5,  length: 0.20, inertia: [0.0292, 0.0292, 0.0063], joint: revolute, axis: [0, 1, 0], torque_limit: 3}
