# ffsm3: 3-DOF free-floating manipulator, spec §2.2 (dissertation Table 5.1,
# §5.2). Link 1 (the mast) is rigidly fixed to the base; the three actuated
# joints are J1 (yaw) at the mast's top, J2 and J3 (pitch). EE = distal end
# of link 4, at (0, 0, 2.325) at home. Torque limits 3 N·m.
# The fixed-base variant of §5.2.1 is this model with the base welded to the
# world (scenario `reach3-fixed-base`; in code `with_fixed_base`).
# Format: docs/physics.md.
name: ffsm3
# 12 substeps for the default physics preset (8 for the others): at 8 this
# light arm on a light base misses the 0.02 rad target (0.039 rad / 8.5 mm);
# 12 gives 0.0175 rad / 3.8 mm (`freefloat bench physics --model ffsm3
# --study`, docs/physics.md §3).
default_substeps: 12
base:
  mass: 100                        # kg
  size: 0.75                       # m, cube edge
  inertia: [9.3, 9.3, 9.3]         # kg·m², diag about the CoM
links:
  - {name: mast,  mass: 5,  length: 0.25, inertia: [0.05, 0.05, 0.05], joint: fixed}
  - {name: link2, mass: 5,  length: 0.20, inertia: [0.05, 0.05, 0.05], joint: revolute, axis: [0, 0, 1], torque_limit: 3}
  - {name: link3, mass: 10, length: 0.75, inertia: [0.1, 0.1, 0.1],    joint: revolute, axis: [0, 1, 0], torque_limit: 3}
  - {name: link4, mass: 10, length: 0.75, inertia: [0.1, 0.1, 0.1],    joint: revolute, axis: [0, 1, 0], torque_limit: 3}
