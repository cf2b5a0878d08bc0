# ffsm6-heavy-coupling: the high-coupling variant of ffsm6, spec §2.1
# (dissertation §5.3.3): the same arm (125 kg) on a light base of 425 kg with
# inertia diag(358, 358, 434): arm/base mass ratio 29.4 % ("30 %").
# Everything else as envs/models/ffsm6.yaml. Format: docs/physics.md.
name: ffsm6-heavy-coupling
# As ffsm6: 10 substeps at the default preset (the accuracy study's worst
# joint error 0.012 rad / 2.4 mm; 0.0196 rad at 8, at the 0.02 target).
default_substeps: 10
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
  - {name: link6, mass: 5,  length: 0.20, inertia: [0.0292, 0.0292, 0.0063], joint: revolute, axis: [0, 1, 0], torque_limit: 3}
