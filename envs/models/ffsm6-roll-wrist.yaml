# ffsm6-roll-wrist: ffsm6 with J6 rolling about the axis of link 6 (z at
# home) instead of pitching. Behind the 0.75 m link 5 this locks the tool axis
# to link 5, so many of the dissertation's final poses are out of reach (the
# pose (1, 0, 1) with the gripper along +x by 22°; 21.5 % of the §6.2.1 targets
# cannot succeed: docs/scenarios.md, "Reachability"). Kept to compare with the
# other reading of the dissertation's arm. Everything else as
# envs/models/ffsm6.yaml.
# Format: docs/physics.md.
name: ffsm6-roll-wrist
# The rolling link turns about its own CoM axis: the adaptive split may take
# 0.25 rad per substep (fast: 0.5) where the pitching wrist needs 0.05.
substep_rotation: 0.25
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
  - {name: link6, mass: 5,  length: 0.20, inertia: [0.0292, 0.0292, 0.0063], joint: revolute, axis: [0, 0, 1], torque_limit: 3}
