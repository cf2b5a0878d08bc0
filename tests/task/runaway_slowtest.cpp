// Many full episodes of full-torque policies (uniform, bang-bang, held
// bang-bang, constant) at both physics presets on every built-in arm: the
// process never aborts, nothing diverges, observations stay finite and the
// momenta stay near zero. The fast set runs a shortened version
// (tests/task/divergence_test.cpp).
#include "freefloat/envs/scenario.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "runaway_policies.hpp"

namespace freefloat::envs {
namespace {

TEST(EnvRunawaySlow, ManyFullEpisodesAtBothPresetsOnEveryModel) {
  for (const char* model : {"ffsm6", "ffsm6-heavy-coupling", "ffsm3"}) {
    for (const char* physics : {"default", "fast"}) {
      SCOPED_TRACE(std::string(model) + " / " + physics);
      ScenarioConfig s = load_scenario(std::string(model) == "ffsm3" ? "reach3" : "reach");
      if (std::string(model) != "ffsm3") s.model = model;
      s.physics = physics;
      // 3 x 20 random-policy episodes + 2 constant full-torque ones, 400 steps each.
      const testing_support::RunawayStats st = testing_support::run_runaway_policies(s, 20, 2, 99);
      EXPECT_EQ(st.episodes, 62);
      EXPECT_EQ(st.diverged, 0);
      EXPECT_TRUE(st.all_finite);
      EXPECT_LT(st.max_linear_momentum, 1e-8);
      // Constant full torque for 10 s takes ffsm6's wrist roll to ~4 800 rad/s
      // (its own L_z ~30 kg·m²/s); measured |L| from rest there (0 exactly in
      // the true dynamics): default 1.6-1.9, fast 2.9-5.5 (docs/physics.md,
      // "Runaway rates"). ffsm3: 0.03 / 0.21.
      EXPECT_LT(st.max_angular_momentum, std::string(physics) == "fast" ? 10.0 : 4.0);
      std::printf("%s %s: episodes %d, peak joint rate %.0f rad/s, max substeps %d, |L| %.3g\n",
                  model, physics, st.episodes, st.max_joint_rate, st.max_substeps,
                  st.max_angular_momentum);
    }
  }
}

}  // namespace
}  // namespace freefloat::envs
