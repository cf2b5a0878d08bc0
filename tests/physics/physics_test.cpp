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
