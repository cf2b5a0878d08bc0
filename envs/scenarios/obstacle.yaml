# obstacle: spec §5 (dissertation §5.4), 6-DOF with a fixed obstacle.
# Format: docs/scenarios.md.
description: "6-DOF reach (0.8, 0, 1.6) past an obstacle at (1.5, 0, 1)"
model: ffsm6
physics: default
episode_steps: 400        # spec §3
joints: {home: true}
target:
  position: [0.8, 0, 1.6]
  orientation: [0.707, 0, 0.707, 0]   # spec §5
obstacle:
  position: [1.5, 0, 1]
  radius: 0.1             # m, Table 5.6
reward:                  # spec §4 table, row "§5.4 obstacle (6-DOF)"
  k_d: 0.1                # per m of d (eq. 4.42)
  k_theta: 0.001          # per degree of ϑ (eq. 4.40-4.42)
  k_dd: 0                 # §5.2.3 change-of-distance guidance, off
  d0: 0.20                # m (eq. 4.44; also the spec §6 success threshold)
  theta0_deg: 30
  r_d: 1
  r_theta: 2
  p_l: 0.5                # self-collision (eq. 4.46), CoM measure as the dissertation
  d_l: 0.3
  self_collision_measure: com
  p_base: 0.5             # link-base contact: project addition (spec §4, dissertation §8.2); 0 = dissertation reward
  base_margin: 0.0
  p_ob: 0.5               # obstacle (eq. 4.48), CoM measure, sphere radius 0.1 m (Table 5.6)
  d_ob: 0.3
  obstacle_measure: com
  p_cone: 0               # cone shield (eq. 4.49) off: spec §4 gives no value
  p_j: 0                  # velocity penalty variant: 0.005 (spec §4 table)
noise:                   # spec §5 eq. 5.5 (gaussian) / 5.6 (uniform); variant switch
  kind: none
  scale: 0.1
terminate_on: {}          # none, as in the dissertation (keys: self_collision, base_contact, obstacle_collision, outside_cone, success)
