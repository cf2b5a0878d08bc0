# envs: the free-floating manipulator environment, in two layers.
#   physics/ (freefloat::physics): model descriptions, the ODE multibody
#            simulation, forward kinematics, open-loop rollout (spec §2, §3, §7).
#   task/    (freefloat::envs): reward, scenarios, noise, observation, the
#            Gymnasium-shaped Env and the vectorised EnvPool (spec §4, §5).
# The split keeps the physics testable and reusable (rollout, bridge) without
# any notion of reward or learning.
add_subdirectory(physics)
add_subdirectory(task)
