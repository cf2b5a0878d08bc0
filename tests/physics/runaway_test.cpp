// Physics at runaway rates: the adaptive substeps, the divergence guard that
// stops before ODE aborts the process, unwrapping of fast joints, and the
// rollout's error when a torque file spins the arm beyond what it can follow.
#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/rollout.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

namespace freefloat::envs {
namespace {

using ::testing::HasSubstr;

bool finite(const ArmState& s) {
  return s.q.allFinite() && s.dq.allFinite() && s.ee.position.allFinite() &&
         s.base.position.allFinite() && s.angular_momentum.allFinite() &&
         std::isfinite(s.kinetic_energy);
}

// Full torque on every joint, the same sign for the whole run: the fastest
// spin-up the limits allow (a roll wrist, ffsm6-roll-wrist's J6, gains ~480
// rad/s per second; ffsm6's pitching J6 ~40).
JointVector full_torque(const ModelDescription& m) { return m.torque_limits(); }

TEST(PhysicsRunaway, FixedSubstepsStopCleanlyInsteadOfAborting) {
  const ModelDescription m = load_model("ffsm6-roll-wrist");
  PhysicsOptions o = PhysicsOptions::preset("fast");
  o.max_substep_rotation = 0.0;  // no adaptive split: the guard must catch it
  Physics sim(m, o);
  const JointVector u = full_torque(m);
  int k = 0;
  for (; k < 400 && !sim.diverged(); ++k) sim.step(u);
  ASSERT_TRUE(sim.diverged()) << "full wrist torque at 6.25 ms substeps should outrun the guard";
  // ~240 rad/s: kDivergedRotation (1.5 rad) per 6.25 ms substep, reached after ~0.5 s.
  EXPECT_LT(k, 40);
  EXPECT_THAT(sim.divergence_message(), HasSubstr("link6"));
  EXPECT_THAT(sim.divergence_message(), HasSubstr("rad per substep"));
  const ArmState s = sim.state();
  EXPECT_TRUE(finite(s)) << "the state stays at the last good substep";
  EXPECT_GT(s.dq[5], 200.0);
  EXPECT_THROW(sim.step(u), std::logic_error);
  sim.reset({JointVector::Zero(6), {}, {}});
  EXPECT_FALSE(sim.diverged());
  EXPECT_TRUE(sim.divergence_message().empty());
  sim.step(u);
  EXPECT_FALSE(sim.diverged());
}

TEST(PhysicsRunaway, NonFiniteTorquesAreRefusedBeforeOde) {
  // A NaN torque would make ODE assert inside dWorldStep (the quaternion
  // update normalises a NaN): refused up front, the state untouched.
  const ModelDescription m = load_model("ffsm6");
  Physics sim(m);
  JointVector u = JointVector::Zero(6);
  u[4] = std::numeric_limits<double>::infinity();
  try {
    sim.step(u);
    ADD_FAILURE() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("torque 5"));
  }
  EXPECT_FALSE(sim.diverged());
  EXPECT_EQ(sim.state().time, 0.0);
  sim.step(JointVector::Zero(6).eval());
  EXPECT_TRUE(finite(sim.state()));
}

// 2.5 s (100 control steps) of full torque on every joint at a preset,
// against the same scheme at fixed 256 substeps (0.1 ms).
struct SpinUp {
  int most_substeps = 0;
  double worst_ee = 0.0;  // m, against the reference
  double worst_l = 0.0;   // kg m^2/s, |L| from rest (0 in the true dynamics)
  ArmState last, reference;
};

SpinUp full_torque_spin_up(const ModelDescription& m, const PhysicsOptions& o) {
  const JointVector u = full_torque(m);
  Physics sim(m, o);
  PhysicsOptions ro = o;
  ro.substeps = 256;
  ro.max_substep_rotation = 0.0;
  Physics ref(m, ro);
  SpinUp out;
  for (int k = 0; k < 100; ++k) {
    sim.step(u);
    ref.step(u);
    EXPECT_FALSE(sim.diverged()) << sim.divergence_message();
    EXPECT_FALSE(ref.diverged()) << ref.divergence_message();
    if (sim.diverged() || ref.diverged()) break;
    out.most_substeps = std::max(out.most_substeps, sim.last_substeps());
    sim.read_state(out.last);
    ref.read_state(out.reference);
    out.worst_ee =
        std::max(out.worst_ee, (out.last.ee.position - out.reference.ee.position).norm());
    out.worst_l = std::max(out.worst_l, out.last.angular_momentum.norm());
  }
  std::printf("%s: peak %d substeps, EE error %.3g m, |L| %.3g kg m^2/s\n", m.name.c_str(),
              out.most_substeps, out.worst_ee, out.worst_l);
  return out;
}

// The roll wrist to ~1 200 rad/s. Measured (docs/physics.md, "Runaway
// rates"): default 1.6 mm / |L| 0.061, fast 6.4 mm / 0.24.
TEST(PhysicsRunaway, AdaptiveSubstepsFollowAFullTorqueSpinUpOfARollWrist) {
  const ModelDescription m = load_model("ffsm6-roll-wrist");
  for (const char* preset : {"default", "fast"}) {
    SCOPED_TRACE(preset);
    const PhysicsOptions o = PhysicsOptions::preset(preset, m);  // 0.25 / 0.5 rad per substep
    const SpinUp r = full_torque_spin_up(m, o);
    EXPECT_GT(r.reference.dq[5], 1000.0);
    EXPECT_GT(r.most_substeps, o.substeps * 4) << "the split must engage at these rates";
    EXPECT_LE(r.most_substeps, o.max_substeps);
    const bool fast = std::string(preset) == "fast";
    EXPECT_LT(r.worst_ee, fast ? 0.02 : 0.01);
    EXPECT_LT(r.last.angular_momentum.norm(), fast ? 0.5 : 0.15);
    EXPECT_LT(r.last.linear_momentum.norm(), 1e-9);
  }
}

// ffsm6's pitching wrist: J6 reaches ~100 rad/s in 2.5 s with link 6's CoM
// whirling round its hinge, the hardest case for ODE's maximal coordinates
// per radian turned. Measured: default (0.05 rad per substep) 24 mm / |L|
// 0.013, fast (0.1) 0.18 m / 0.052; at 0.25 rad per substep the default
// preset was 0.39 m off.
TEST(PhysicsRunaway, AdaptiveSubstepsFollowAFullTorqueSpinUpOfThePitchingWrist) {
  const ModelDescription m = load_model("ffsm6");
  for (const char* preset : {"default", "fast"}) {
    SCOPED_TRACE(preset);
    PhysicsOptions o = PhysicsOptions::preset(preset, m);
    o.substeps = PhysicsOptions::preset(preset).substeps;  // the figures above: 8 / 4 base
    const SpinUp r = full_torque_spin_up(m, o);
    EXPECT_GT(r.reference.dq[5], 90.0);
    EXPECT_GT(r.most_substeps, o.substeps * 2) << "the split must engage at these rates";
    const bool fast = std::string(preset) == "fast";
    EXPECT_LT(r.worst_ee, fast ? 0.4 : 0.04);
    EXPECT_LT(r.worst_l, fast ? 0.3 : 0.03);
    EXPECT_LT(r.last.linear_momentum.norm(), 1e-9);
  }
}

TEST(PhysicsRunaway, AdaptiveSplitDoesNotEngageAtModerateRates) {
  // The accuracy study's torques (peaks ~10 rad/s) run at the preset's substeps.
  const ModelDescription m = load_model("ffsm6");
  const TorqueTable t = moderate_torques(m, 1000, 400, 0.025);
  for (const char* preset : {"default", "fast"}) {
    SCOPED_TRACE(preset);
    Physics sim(m, PhysicsOptions::preset(preset));
    for (const JointVector& u : t.u) {
      sim.step(u);
      ASSERT_EQ(sim.last_substeps(), sim.options().substeps);
    }
  }
}

TEST(PhysicsRunaway, FastSpinKeepsEnergyAndUnwrapsTheAngle) {
  // Arm straight up, wrist roll spinning at 300 rad/s, no torque: by symmetry
  // about z the spin stays constant, so q6(t) = 300 t. 7.5 rad per control
  // step: unwrapping from the angle alone would alias; and the split must
  // keep the kinetic energy.
  const ModelDescription m = load_model("ffsm6-roll-wrist");
  Physics sim(m);
  JointVector dq = JointVector::Zero(6);
  dq[5] = 300.0;
  sim.reset({JointVector::Zero(6), dq, {}});
  const double ke0 = sim.state().kinetic_energy;
  const JointVector zero = JointVector::Zero(6);
  for (int k = 0; k < 40; ++k) sim.step(zero);
  EXPECT_GT(sim.last_substeps(), sim.options().substeps);
  const ArmState s = sim.state();
  EXPECT_NEAR(s.dq[5], 300.0, 1e-6 * 300.0);
  EXPECT_NEAR(s.q[5], 300.0 * s.time, 1e-6 * 300.0 * s.time) << "q6 = " << s.q[5];
  EXPECT_NEAR(s.kinetic_energy, ke0, 1e-6 * ke0);
}

TEST(PhysicsRunaway, OptionsAreValidated) {
  PhysicsOptions o;
  o.max_substep_rotation = 1.5;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.max_substep_rotation = -0.1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.max_substep_rotation = 0.0;
  EXPECT_NO_THROW(o.validate());
  o.max_substeps = 0;
  try {
    o.validate();
    ADD_FAILURE() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("max_substeps = 0"));
  }
}

TEST(PhysicsRunaway, RolloutRefusesToWriteADivergedMotion) {
  const ModelDescription m = load_model("ffsm6-roll-wrist");
  PhysicsOptions o = PhysicsOptions::preset("fast");
  o.max_substep_rotation = 0.0;
  TorqueTable t;
  for (int k = 0; k < 80; ++k) {
    t.t.push_back(0.025 * k);
    t.u.push_back(full_torque(m));
  }
  Physics sim(m, o);
  try {
    (void)rollout_csv(sim, t);
    ADD_FAILURE() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("torque row"));
    EXPECT_THAT(e.what(), HasSubstr("ran away"));
  }
}

}  // namespace
}  // namespace freefloat::envs
