# Learning run: spec §5 `random-target`, the
# dissertation's §6.2.1 scenario (6-DOF ffsm6, target position drawn per
# episode), trained by `freefloat train` on the local cluster. The spec §6
# success definition is unchanged (d < 0.15 m and theta < 15 deg at the end of
# the 400-step episode), and the evaluator scores every snapshot from home on
# the fixed seeded suite below, without noise and without the training starts.
#
# What differs from spec §6 and why (docs/learning.md, "ffsm6 after the
# ingest window" and "Rate feedback in the policy", has the runs behind each):
# - TD3 with actor lr 3e-4 and tau 0.005, smaller networks (128, 128) and
#   observation normalisation: the settings that made the 3-DOF learning
#   check learn within a CI budget; the dissertation needed 45 h for 72 % with
#   spec §6's DDPG, far beyond what a 2-core VM shares.
# - Rate feedback in the policy (learner.joint_rate_feedback, per rad/s):
#   action = clamp(tanh(net) - g * dq, -1, 1). Without it no run learned even
#   to hold a target it started on (runs K, K2 vs K3, K4).
# - Reward shaping 10x spec §4's 6-DOF row: k_d 1 per m, k_theta 0.01 per
#   degree (bonuses r_d 1 / r_theta 2, p_l and the success test as spec).
#   With 0.1 and 0.001 the pull towards the target is ~0.1 per step, the size
#   of the rate penalty and far below the critic's TD noise: runs L and M
#   stayed at 0 % and drifted away from the targets; run N, this config,
#   approaches them (docs/learning.md, run N).
# - Joint-rate penalty p_j 0.005 (spec §4's "0 or 0.005"): keeps the light
#   wrist joints from spinning.
# - Training starts (actors only): half of the resets put the arm at rest
#   somewhere on the joint-space line from home to the IK solution of the
#   drawn target pose, so the bonus region is visited at all.
# - Learning features sin/cos(q) and the orientation-error vector appended to
#   the observation (docs/observation.md).
# - 3-step returns, exploration sigma 0.1 scaled per joint (J1 x 0.5, the
#   forearm roll J4 x 0.3: its link turns about its own light axis), no
#   uniform-random warm-up (it spins every joint). The pitching wrist J6
#   takes factor 1 in the noise and the rate feedback, as J5.
# - No hindsight relabelling: with 4 relabelled goals per step the critic
#   grew optimistic about moving anywhere and the return fell (run L).
# - Replay 1 000 000 (spec §6 allows larger), 0.5 updates per env step,
#   action L2 1.0 on the actor loss (keeps the actor off tanh saturation).
scenario: random-target
scenario_overrides:
  observation: {joint_sincos: true, orientation_error: true}
  reward: {p_j: 0.005, k_d: 1.0, k_theta: 0.01}
  training_starts: {toward_target: 0.5}
seed: 1
envs: 8
max_env_steps: 4000000   # the dissertation's 10 000 episodes x 400 steps
learning_starts: 5000
random_steps: 0
hindsight_goals: 0
updates_per_env_step: 0.5
report_seconds: 30
learner:
  hidden: [128, 128]
  tau: 0.005
  algorithm: td3
  actor_lr: 0.0003
  replay_capacity: 1000000
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.1
  n_step: 3
  actor_action_l2: 1.0
  action_noise_scale: [0.5, 1, 1, 0.3, 1, 1]
  joint_rate_feedback: [0.25, 1, 1, 0.25, 1, 1]
evaluation:
  every_env_steps: 50000
  episodes: 30
  seed: 1000
