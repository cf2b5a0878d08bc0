# reach3: spec §5 (dissertation §5.2.2-5.2.3), ffsm3 free-floating.
# Format: docs/scenarios.md. The §5.2.3 improved reward is an override:
#   reward: {k_d: 0, k_dd: 30, p_l: 0.5}
description: "3-DOF, free base, reach (0.75, 0, 0.75)"
model: ffsm3
physics: default
episode_steps: 400        # spec §3
joints: {home: true}
target:
  position: [0.75, 0, 0.75]
  orientation: [1, 0, 0, 0]   # unused: no orientation goal in the 3-DOF cases
reward:                  # spec §4 table, row "§5.2.2 (3-DOF)"; no orientation goal
  k_d: 30
  k_theta: 0
  k_dd: 0                 # §5.2.3 variant: k_d: 0, k_dd: 30, p_l: 0.5 (eq. 5.3)
  d0: 0.1
  r_d: 0.2
  r_theta: 0
  p_l: 0                  # "—" in the spec table; flag still reported (d_l 0.3, CoM)
  d_l: 0.3
  p_base: 0
  p_ob: 0
  p_cone: 0
  p_j: 0
  success_needs_orientation: false   # spec §6: the 3-DOF cases judge d only
noise:                   # spec §5 eq. 5.5 (gaussian) / 5.6 (uniform); variant switch
  kind: none
  scale: 0.1
terminate_on: {}          # none, as in the dissertation (keys: self_collision, base_contact, obstacle_collision, outside_cone, success)
