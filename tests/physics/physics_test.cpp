// Physics: conservation laws, energy balance, coupling, joint conventions.
#include "freefloat/envs/physics.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/envs/model.hpp"
#include "freefloat/envs/rollout.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

namespace freefloat::envs {
namespace {

// Moderate smooth torques within the limits (peak joint rates ~10 rad/s).
struct SmoothTorques {
  TorqueTable table;
  SmoothTorques(const ModelDescription& m, std::uint64_t seed)
      : table(moderate_torques(m, seed, 400, 0.025)) {}
  const JointVector& at(int k) const { return table.u[k]; }
};

TEST(Physics, ResetStateIsHomeAtRest) {
  const ModelDescription m = load_model("ffsm6");
  Physics sim(m);
  const ArmState s = sim.state();
  EXPECT_EQ(s.time, 0.0);
  EXPECT_TRUE(s.base.position.isZero(1e-15));
  EXPECT_TRUE(s.base.orientation.isApprox(Eigen::Quaterniond::Identity()));
  EXPECT_TRUE(s.ee.position.isApprox(Eigen::Vector3d(0, 0, 2.725), 1e-12));
  EXPECT_TRUE(s.q.isZero());
  EXPECT_TRUE(s.dq.isZero());
  EXPECT_TRUE(s.linear_momentum.isZero());
  EXPECT_TRUE(s.angular_momentum.isZero());
  EXPECT_EQ(s.kinetic_energy, 0.0);
}

TEST(Physics, ResetToAConfigurationMatchesForwardKinematics) {
  const ModelDescription m = load_model("ffsm6");
  Physics sim(m);
  JointVector q(6);
  q << 0.3, -0.5, 1.1, 2.0, -0.7, 3.0;
  sim.reset({q, {}, {}});
  const ArmState s = sim.state();
  ArmState fk;
  forward_kinematics(m, Pose{}, q, fk);
  EXPECT_TRUE(s.q.isApprox(q, 1e-12));
  EXPECT_TRUE(s.ee.position.isApprox(fk.ee.position, 1e-12));
  EXPECT_TRUE(s.ee.orientation.isApprox(fk.ee.orientation, 1e-12));
  EXPECT_TRUE(s.link_com.isApprox(fk.link_com, 1e-12));
}

TEST(Physics, PositiveTorqueGivesPositiveJointAcceleration) {
  const ModelDescription m = load_model("ffsm6");
  for (int j = 0; j < 6; ++j) {
    SCOPED_TRACE(j);
    Physics sim(m);
    JointVector u = JointVector::Zero(6);
    u[j] = 1.0;
    sim.step(u);
    const ArmState s = sim.state();
    EXPECT_GT(s.dq[j], 0.0);
    EXPECT_GT(s.q[j], 0.0);
  }
}

TEST(Physics, InitialJointRatesAndBaseTwistAreReadBack) {
  const ModelDescription m = load_model("ffsm6");
  Physics sim(m);
  JointVector dq(6);
  dq << 0.5, -0.2, 0.3, 1.0, -0.4, 2.0;
  Twist base{{0.01, -0.02, 0.03}, {0.001, 0.002, -0.003}};
  sim.reset({JointVector::Constant(6, 0.2), dq, base});
  const ArmState s = sim.state();
  EXPECT_TRUE(s.dq.isApprox(dq, 1e-12));
  EXPECT_TRUE(s.base_twist.linear.isApprox(base.linear, 1e-12));
  EXPECT_TRUE(s.base_twist.angular.isApprox(base.angular, 1e-12));
}

// From rest under internal torques only, the system's momentum stays zero
// (spec §1): linear at round-off, angular below 0.1 kg·m²/s (the bound).
TEST(Physics, MomentumStaysZeroFromRest) {
  for (const char* name : {"ffsm6", "ffsm6-heavy-coupling", "ffsm3"}) {
    SCOPED_TRACE(name);
    const ModelDescription m = load_model(name);
    Physics sim(m);
    const SmoothTorques torques(m, 7);
    ArmState s;
    double max_p = 0, max_l = 0;
    for (int k = 0; k < 400; ++k) {
      sim.step(torques.at(k));
      sim.read_state(s);
      max_p = std::max(max_p, s.linear_momentum.norm());
      max_l = std::max(max_l, s.angular_momentum.norm());
    }
    EXPECT_LT(max_p, 1e-9);
    EXPECT_LT(max_l, 0.1);
    EXPECT_GT(s.dq.cwiseAbs().maxCoeff(), 0.1);  // it did move
  }
}

TEST(Physics, MomentumIsConstantWithAnInitialBaseTwist) {
  const ModelDescription m = load_model("ffsm6");
  Physics sim(m);
  Twist base{{0.05, -0.02, 0.01}, {0.01, -0.02, 0.015}};
  JointVector dq = JointVector::Constant(6, 0.3);
  sim.reset({JointVector::Constant(6, 0.1), dq, base});
  const ArmState s0 = sim.state();
  ASSERT_GT(s0.linear_momentum.norm(), 10.0);
  ASSERT_GT(s0.angular_momentum.norm(), 10.0);
  const SmoothTorques torques(m, 11);
  ArmState s;
  double max_dp = 0, max_dl = 0;
  for (int k = 0; k < 400; ++k) {
    sim.step(torques.at(k));
    sim.read_state(s);
    max_dp = std::max(max_dp, (s.linear_momentum - s0.linear_momentum).norm());
    max_dl = std::max(max_dl, (s.angular_momentum - s0.angular_momentum).norm());
  }
  EXPECT_LT(max_dp, 1e-9 * s0.linear_momentum.norm() + 1e-9);
  EXPECT_LT(max_dl, 0.1);
}

}  // namespace
}  // namespace freefloat::envs

namespace freefloat::envs {
namespace {

// Torques held over a step do work u·Δq exactly, so the kinetic energy
// change must equal the summed work up to the integration error (docs:
// under 0.02 J at the default settings on this profile, KE ~ tens of J).
TEST(Physics, KineticEnergyChangeEqualsJointWork) {
  const ModelDescription m = load_model("ffsm6");
  Physics sim(m);
  const TorqueTable t = moderate_torques(m, 3, 400, 0.025);
  ArmState prev = sim.state(), s;
  double work = 0.0, worst = 0.0, peak_ke = 0.0;
  for (int k = 0; k < 400; ++k) {
    sim.step(t.u[k]);
    sim.read_state(s);
    work += t.u[k].dot(s.q - prev.q);
    worst = std::max(worst, std::abs(s.kinetic_energy - work));
    peak_ke = std::max(peak_ke, s.kinetic_energy);
    prev = s;
  }
  EXPECT_GT(peak_ke, 1.0);
  EXPECT_LT(worst, 0.02) << "peak KE " << peak_ke;
}

std::vector<ArmState> run(const ModelDescription& m, const PhysicsOptions& o,
                          const TorqueTable& t) {
  Physics sim(m, o);
  std::vector<ArmState> out(t.u.size() + 1);
  sim.read_state(out[0]);
  for (std::size_t k = 0; k < t.u.size(); ++k) {
    sim.step(t.u[k]);
    sim.read_state(out[k + 1]);
  }
  return out;
}

double max_joint_difference(const std::vector<ArmState>& a, const std::vector<ArmState>& b) {
  double d = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k)
    d = std::max(d, (a[k].q - b[k].q).cwiseAbs().maxCoeff());
  return d;
}

TEST(Physics, FreeAndFixedBaseGiveDifferentMotion) {
  const ModelDescription m = load_model("ffsm3");
  const TorqueTable t = moderate_torques(m, 5, 200, 0.025);
  const auto free_run = run(m, {}, t);
  const auto fixed_run = run(with_fixed_base(m), {}, t);
  EXPECT_GT(max_joint_difference(free_run, fixed_run), 0.05);
  // The welded base does not move at all.
  EXPECT_TRUE(fixed_run.back().base.position.isZero(1e-12));
  EXPECT_TRUE(fixed_run.back().base.orientation.isApprox(Eigen::Quaterniond::Identity(), 1e-12));
  EXPECT_GT(free_run.back().base.position.norm(), 1e-3);
}

// The light base (425 kg) recoils more than the heavy one (1700 kg). For a
// small-amplitude motion the base displacement scales with the arm's mass
// over the total mass: (125/550)/(125/1825) = 3.3; assert a band around it.
TEST(Physics, HeavyCouplingBaseMovesMoreByRoughlyTheMassRatio) {
  const TorqueTable t = moderate_torques(load_model("ffsm6"), 9, 80, 0.025);
  double moved[2];
  int i = 0;
  for (const char* name : {"ffsm6", "ffsm6-heavy-coupling"}) {
    const auto r = run(load_model(name), {}, t);
    double d = 0.0;
    for (const auto& s : r) d = std::max(d, s.base.position.norm());
    moved[i++] = d;
  }
  const double ratio = moved[1] / moved[0];
  EXPECT_GT(ratio, 2.3) << moved[0] << " " << moved[1];
  EXPECT_LT(ratio, 4.5) << moved[0] << " " << moved[1];
}

// Second order: halving the substep at the default settings changes the
// 10 s trajectory by well under the 0.02 rad / 1 cm target (docs/physics.md).
TEST(Physics, HalvingTheSubstepChangesTheTrajectoryLittle) {
  const ModelDescription m = load_model("ffsm6");
  const TorqueTable t = moderate_torques(m, 21, 400, 0.025);
  PhysicsOptions fine;
  fine.substeps = 2 * PhysicsOptions{}.substeps;
  const auto a = run(m, {}, t);
  const auto b = run(m, fine, t);
  double ee = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k)
    ee = std::max(ee, (a[k].ee.position - b[k].ee.position).norm());
  EXPECT_LT(max_joint_difference(a, b), 0.015);
  EXPECT_LT(ee, 0.0075);
  EXPECT_GT(max_joint_difference(a, b), 0.0);  // the two runs did differ
}

TEST(Physics, TwoInstancesOnTwoThreadsMatchSequentialBitForBit) {
  const ModelDescription m6 = load_model("ffsm6");
  const ModelDescription m3 = load_model("ffsm3");
  const TorqueTable t6 = moderate_torques(m6, 1, 200, 0.025);
  const TorqueTable t3 = moderate_torques(m3, 2, 200, 0.025);
  const auto seq6 = run(m6, {}, t6);
  const auto seq3 = run(m3, {}, t3);
  std::vector<ArmState> par6, par3;
  std::thread a([&] { par6 = run(m6, {}, t6); });
  std::thread b([&] { par3 = run(m3, {}, t3); });
  a.join();
  b.join();
  ASSERT_EQ(par6.size(), seq6.size());
  for (std::size_t k = 0; k < seq6.size(); ++k) {
    ASSERT_EQ(par6[k].q, seq6[k].q) << k;
    ASSERT_EQ(par6[k].ee.position, seq6[k].ee.position) << k;
    ASSERT_EQ(par3[k].q, seq3[k].q) << k;
    ASSERT_EQ(par3[k].angular_momentum, seq3[k].angular_momentum) << k;
  }
}

TEST(Physics, MoveKeepsTheSimulation) {
  const ModelDescription m = load_model("ffsm6");
  Physics a(m);
  a.step(JointVector::Constant(6, 1.0));
  const ArmState before = a.state();
  Physics b(std::move(a));
  EXPECT_EQ(b.state().q, before.q);
  Physics c(load_model("ffsm3"));
  c = std::move(b);
  EXPECT_EQ(c.joint_count(), 6);
  EXPECT_EQ(c.state().q, before.q);
}

TEST(Physics, WrongSizesAndBadOptionsAreRefused) {
  const ModelDescription m = load_model("ffsm6");
  Physics sim(m);
  EXPECT_THROW(sim.step(JointVector::Zero(5)), std::invalid_argument);
  EXPECT_THROW(sim.reset({JointVector::Zero(3), {}, {}}), std::invalid_argument);
  PhysicsOptions bad;
  bad.substeps = 0;
  EXPECT_THROW(Physics(m, bad), std::invalid_argument);
  bad = {};
  bad.control_dt = -1;
  EXPECT_THROW(Physics(m, bad), std::invalid_argument);
  EXPECT_THROW(PhysicsOptions::preset("turbo"), std::invalid_argument);
  EXPECT_EQ(PhysicsOptions::preset("default").substeps, PhysicsOptions{}.substeps);
  EXPECT_LT(PhysicsOptions::preset("fast").substeps, PhysicsOptions{}.substeps);
}

TEST(Physics, JointAnglesAreUnwrappedPastPi) {
  // A roll wrist (J6 about the last link's axis, tiny inertia) spun by a
  // constant torque passes pi many times; q must grow continuously, not wrap.
  const ModelDescription m = load_model("ffsm6-roll-wrist");
  Physics sim(m);
  JointVector u = JointVector::Zero(6);
  u[5] = 0.05;
  double prev = 0.0;
  for (int k = 0; k < 200; ++k) {
    sim.step(u);
    const double q6 = sim.state().q[5];
    ASSERT_GE(q6, prev);
    prev = q6;
  }
  EXPECT_GT(prev, 4 * M_PI);
}

}  // namespace
}  // namespace freefloat::envs
