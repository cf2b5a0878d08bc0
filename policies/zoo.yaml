# The trained snapshots shipped with the repository (policies/README.md).
# tests/zoo/zoo_test.cpp evaluates each on its suite and fails when its
# success falls more than 10 points below success_pct.
policies:
  - name: s5.3.1-reach
    snapshot: s5.3.1-reach/policy.pb
    config: s5.3.1-reach/config.yaml
    suite: {episodes: 5, seed: 424242}
    success_pct: 100
    measured: "freefloat evaluate --policy policies/s5.3.1-reach/policy.pb --config policies/s5.3.1-reach/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-20): 100 %"
  - name: s5.3.2-reach-velocity-penalty
    snapshot: s5.3.2-reach-velocity-penalty/policy.pb
    config: s5.3.2-reach-velocity-penalty/config.yaml
    suite: {episodes: 5, seed: 424242}
    success_pct: 100
    measured: "freefloat evaluate --policy policies/s5.3.2-reach-velocity-penalty/policy.pb --config policies/s5.3.2-reach-velocity-penalty/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-20): 100 %"
  - name: reach3-fixed-base-random-target
    snapshot: reach3-fixed-base-random-target/policy.pb
    config: reach3-fixed-base-random-target/config.yaml
    suite: {episodes: 20, seed: 424242}
    success_pct: 100
    measured: "freefloat evaluate --policy policies/reach3-fixed-base-random-target/policy.pb --config policies/reach3-fixed-base-random-target/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-20): 100 %"
  - name: s5.4.1-obstacle
    snapshot: s5.4.1-obstacle/policy.pb
    config: s5.4.1-obstacle/config.yaml
    suite: {episodes: 5, seed: 424242}
    success_pct: 100
    measured: "freefloat evaluate --policy policies/s5.4.1-obstacle/policy.pb --config policies/s5.4.1-obstacle/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-20): 100 %, capture + avoid 100 %"
  - name: s6.3.1-random-joints-velocity-penalty
    snapshot: s6.3.1-random-joints-velocity-penalty/policy.pb
    config: s6.3.1-random-joints-velocity-penalty/config.yaml
    suite: {episodes: 5, seed: 424242}
    success_pct: 100
    measured: "freefloat evaluate --policy policies/s6.3.1-random-joints-velocity-penalty/policy.pb --config policies/s6.3.1-random-joints-velocity-penalty/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-20): 100 %, capture + avoid 61 %"
  - name: s6.3.1-random-joints
    snapshot: s6.3.1-random-joints/policy.pb
    config: s6.3.1-random-joints/config.yaml
    suite: {episodes: 5, seed: 424242}
    success_pct: 98
    measured: "freefloat evaluate --policy policies/s6.3.1-random-joints/policy.pb --config policies/s6.3.1-random-joints/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-20): 98 %, capture + avoid 67 %"
  - name: s6.3.2-random-joints-obstacle-velocity-penalty
    snapshot: s6.3.2-random-joints-obstacle-velocity-penalty/policy.pb
    config: s6.3.2-random-joints-obstacle-velocity-penalty/config.yaml
    suite: {episodes: 5, seed: 424242}
    success_pct: 99
    measured: "freefloat evaluate --policy policies/s6.3.2-random-joints-obstacle-velocity-penalty/policy.pb --config policies/s6.3.2-random-joints-obstacle-velocity-penalty/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-21): 99 %, capture + avoid 88 %"
  - name: s6.3.2-random-joints-obstacle
    snapshot: s6.3.2-random-joints-obstacle/policy.pb
    config: s6.3.2-random-joints-obstacle/config.yaml
    suite: {episodes: 100, seed: 424242}
    success_pct: 100
    measured: "freefloat evaluate --policy policies/s6.3.2-random-joints-obstacle/policy.pb --config policies/s6.3.2-random-joints-obstacle/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-21): 100 %, capture + avoid 89 %"
  - name: s6.3.3-random-all
    snapshot: s6.3.3-random-all/policy.pb
    config: s6.3.3-random-all/config.yaml
    suite: {episodes: 100, seed: 424242}
    success_pct: 85
    measured: "freefloat evaluate --policy policies/s6.3.3-random-all/policy.pb --config policies/s6.3.3-random-all/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-21): 85 %, capture + avoid 67 %"
  - name: s6.3.2-random-joints-obstacle-noisy
    snapshot: s6.3.2-random-joints-obstacle-noisy/policy.pb
    config: s6.3.2-random-joints-obstacle-noisy/config.yaml
    suite: {episodes: 100, seed: 424242}
    success_pct: 100
    measured: "freefloat evaluate --policy policies/s6.3.2-random-joints-obstacle-noisy/policy.pb --config policies/s6.3.2-random-joints-obstacle-noisy/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-21): 100 %, capture + avoid 89 %"
  - name: s6.2.2-random-target-orientation
    snapshot: s6.2.2-random-target-orientation/policy.pb
    config: s6.2.2-random-target-orientation/config.yaml
    suite: {episodes: 100, seed: 424242}
    success_pct: 50
    measured: "freefloat evaluate --policy policies/s6.2.2-random-target-orientation/policy.pb --config policies/s6.2.2-random-target-orientation/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-21): 50 %"
  - name: s6.3.3-random-all-noisy
    snapshot: s6.3.3-random-all-noisy/policy.pb
    config: s6.3.3-random-all-noisy/config.yaml
    suite: {episodes: 100, seed: 424242}
    success_pct: 71
    measured: "freefloat evaluate --policy policies/s6.3.3-random-all-noisy/policy.pb --config policies/s6.3.3-random-all-noisy/config.yaml --episodes 100 --seed 424242 (2-core AMD EPYC VM, 2026-12-21): 71 %, capture + avoid 57 %"
