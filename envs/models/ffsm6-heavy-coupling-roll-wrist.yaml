# ffsm6-heavy-coupling-roll-wrist: ffsm6-heavy-coupling with J6 rolling
# about z (as ffsm6-roll-wrist). Format: docs/physics.md.
name: ffsm6-heavy-coupling-roll-wrist
# The rolling link turns about its own CoM axis: the adaptive split may take
# 0.25 rad per substep (fast: 0.5) where the pitching wrist needs 0.05.
substep_rotation: 0.25
base:
  mass: 425                        # kg
  size: 0.75                       # m, cube edge
  inertia: [358, 358, 434]         # kg·m², diag about the CoM
links:
  - {name: link1, mass: 5,  length: 0.25, inertia: [0.0292, 0.0292, 0.0063], joint: revolute, axis: [0, 0, 1], torque_limit: 6}
  - {name: link2, mass: 5,  length: 0.20, inertia: [0.0292, 0.0292, 0.0063], joint: revolute, axis: [0, 1, 0], torque_limit: 6}
  - {name: link3, mass: 50, length: 0.75, inertia: [26.1, 26.1, 0.0625],     joint: revolute, axis: [0, 1, 0], torque_limit: 6}
  - {name: link4, mass: 10, length: 0.20, inertia: [0.215, 0.215, 0.0125],   joint: revolute, axis: [0, 0, 1], torque_limit: 3}
  - {name: link5, mass: 50, length: 0.75, inertia: [26.1, 26.1, 0.0625],     joint: revolute, axis: [0, 1, 0], torque_limit: 3}
  - {name: link6, mass: 5,  length: 0.20, inertia: [0.0292, 0.0292, 0.0063], joint: revolute, axis: [0, 0, 1], torque_limit: 3}
