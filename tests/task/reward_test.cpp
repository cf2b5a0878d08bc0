// Reward terms of spec §4 against hand-computed values.
#include "freefloat/envs/reward.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace freefloat::envs {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A straight-up three-link arm: link i from z = 0.5 i to 0.5 (i + 1).
ArmState straight_arm(int links = 3) {
  ArmState arm;
  arm.link_count = links;
  arm.link_com.resize(3, links);
  arm.link_proximal.resize(3, links);
  arm.link_distal.resize(3, links);
  for (int i = 0; i < links; ++i) {
    arm.link_proximal.col(i) = Eigen::Vector3d(0, 0, 1.0 + 0.5 * i);
    arm.link_distal.col(i) = Eigen::Vector3d(0, 0, 1.0 + 0.5 * (i + 1));
    arm.link_com.col(i) = 0.5 * (arm.link_proximal.col(i) + arm.link_distal.col(i));
  }
  arm.q.setZero(links);
  arm.dq.setZero(links);
  arm.ee.position = arm.link_distal.col(links - 1);
  return arm;
}

const double kRadii[8] = {0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05};

TEST(OrientationError, SameForQAndMinusQ) {
  const Eigen::Quaterniond t(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Quaterniond e(Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()));
  const Eigen::Quaterniond minus_e(-e.w(), -e.x(), -e.y(), -e.z());
  EXPECT_NEAR(orientation_error(t, e), orientation_error(t, minus_e), 1e-12);
  EXPECT_NEAR(orientation_error(t, t), 0.0, 1e-6);
  const Eigen::Quaterniond minus_t(-t.w(), -t.x(), -t.y(), -t.z());
  EXPECT_NEAR(orientation_error(t, minus_t), 0.0, 1e-6);
}

TEST(OrientationError, KnownAngle) {
  const Eigen::Quaterniond t(0.7071067811865476, 0, 0.7071067811865476, 0);  // 90° about y
  EXPECT_NEAR(orientation_error(t, Eigen::Quaterniond::Identity()), kPi / 2, 1e-12);
  const Eigen::Quaterniond r(Eigen::AngleAxisd(3.0, Eigen::Vector3d::UnitX()));
  EXPECT_NEAR(orientation_error(r, Eigen::Quaterniond::Identity()), 3.0, 1e-9);
  // 200° is the same as 160° the other way round: ϑ <= π.
  const Eigen::Quaterniond big(Eigen::AngleAxisd(200.0 * kPi / 180, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(orientation_error(big, Eigen::Quaterniond::Identity()), 160.0 * kPi / 180, 1e-9);
}

TEST(Cone, CasesOfEquation449) {
  ConeConfig cone;  // h = 0.3, r = 0.15, axis -z of the target
  Pose target;
  target.position = Eigen::Vector3d(1, 2, 3);
  auto in = [&](double x, double y, double z) {
    return inside_cone(cone, target, target.position + Eigen::Vector3d(x, y, z));
  };
  EXPECT_TRUE(in(0, 0, 0));         // apex
  EXPECT_TRUE(in(0, 0, -0.15));     // on the axis
  EXPECT_TRUE(in(0.1, 0, -0.3));    // base plane, inside the radius
  EXPECT_TRUE(in(0, 0.149, -0.3));  // base plane, just inside the rim
  EXPECT_FALSE(in(0.16, 0, -0.3));  // base plane, outside the radius
  EXPECT_TRUE(in(0.07, 0, -0.15));  // half height: radius limit 0.075
  EXPECT_FALSE(in(0.08, 0, -0.15));
  EXPECT_FALSE(in(0, 0, 0.01));    // behind the apex (z > h in eq. 4.49's frame)
  EXPECT_FALSE(in(0, 0, -0.31));   // beyond the base (z < 0)
  EXPECT_FALSE(in(0.01, 0, 0.0));  // at the apex height but off axis
}

TEST(Cone, FollowsTargetOrientation) {
  ConeConfig cone;
  Pose target;
  target.orientation = Eigen::Quaterniond(0.7071067811865476, 0, 0.7071067811865476, 0);
  // The target's -z is the inertial -x: the cone opens towards -x.
  EXPECT_TRUE(inside_cone(cone, target, Eigen::Vector3d(-0.2, 0.05, 0)));
  EXPECT_FALSE(inside_cone(cone, target, Eigen::Vector3d(0, 0, -0.2)));
  EXPECT_FALSE(inside_cone(cone, target, Eigen::Vector3d(0.2, 0, 0)));
}

TEST(Geometry, SegmentDistance) {
  using V = Eigen::Vector3d;
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(0, 0, 1), V(0.2, 0, 0), V(0.2, 0, 1)), 0.2, 1e-12);
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(1, 0, 0), V(0.5, -1, 1), V(0.5, 1, 1)), 1.0, 1e-12);
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(1, 0, 0), V(2, 0, 0), V(3, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(1, 0, 0), V(0.5, 0, 0), V(0.5, 0, 0)), 0.0, 1e-12);
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(1, 0, 0), V(3, 4, 0), V(3, 4, 0)),
              std::sqrt(4.0 + 16.0), 1e-12);
}

TEST(Geometry, SegmentBoxDistance) {
  Pose box;  // cube of edge 1 at the origin
  using V = Eigen::Vector3d;
  EXPECT_NEAR(segment_box_distance(V(-1, 0, 0.8), V(1, 0, 0.8), box, 1.0), 0.3, 1e-6);
  EXPECT_NEAR(segment_box_distance(V(0, 0, 2), V(0, 0, 0), box, 1.0), 0.0, 1e-9);
  EXPECT_NEAR(segment_box_distance(V(1.5, 1.5, 0), V(1.5, 1.5, 0.2), box, 1.0), std::sqrt(2.0),
              1e-6);
  box.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 4, V::UnitZ()));
  // The rotated cube's corner reaches x = sqrt(2)/2.
  EXPECT_NEAR(segment_box_distance(V(1, -1, 0), V(1, 1, 0), box, 1.0), 1.0 - std::sqrt(0.5), 1e-6);
}

TEST(Reward, EachTermByHand) {
  RewardConfig c;
  c.k_d = 0.1;
  c.k_theta = 0.001;
  c.d0 = 0.6;
  c.theta0 = 100.0 * kPi / 180;
  c.r_d = 1;
  c.r_theta = 2;
  c.p_j = 0.1;
  c.k_dd = 2.0;
  ArmState arm = straight_arm();
  arm.dq.setZero(3);
  arm.dq << 1, 2, 0;
  TaskGeometry g;
  g.base_size = 0.5;  // base cube around the origin, well below the arm
  g.target.position = arm.ee.position + Eigen::Vector3d(0.3, 0.4, 0);  // d = 0.5
  g.target.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()));
  RewardTerms t;
  evaluate_reward(c, g, arm, kRadii, 0.6, t);
  EXPECT_NEAR(t.d, 0.5, 1e-12);
  EXPECT_NEAR(t.theta, kPi / 2, 1e-12);
  EXPECT_NEAR(t.position, -0.05, 1e-12);
  EXPECT_NEAR(t.orientation, -0.09, 1e-12);    // 90° · 0.001
  EXPECT_NEAR(t.distance_change, 0.2, 1e-12);  // -2 · (0.5 - 0.6)
  EXPECT_EQ(t.position_bonus, 1.0);
  EXPECT_EQ(t.orientation_bonus, 2.0);
  EXPECT_NEAR(t.joint_velocity, -0.5, 1e-12);  // -0.1 · (1 + 4)
  EXPECT_FALSE(t.self_collision_flag);
  EXPECT_FALSE(t.base_contact_flag);
  EXPECT_FALSE(t.obstacle_flag);
  EXPECT_TRUE(t.success);
  EXPECT_NEAR(t.total, -0.05 - 0.09 + 0.2 + 1 + 2 - 0.5, 1e-12);

  // No previous step: the change term is 0.
  evaluate_reward(c, g, arm, kRadii, -1.0, t);
  EXPECT_EQ(t.distance_change, 0.0);

  // Orientation bonus needs d < d0 and ϑ < ϑ0.
  c.theta0 = 80.0 * kPi / 180;
  evaluate_reward(c, g, arm, kRadii, -1.0, t);
  EXPECT_EQ(t.position_bonus, 1.0);
  EXPECT_EQ(t.orientation_bonus, 0.0);
  EXPECT_FALSE(t.success);
  c.success_needs_orientation = false;
  evaluate_reward(c, g, arm, kRadii, -1.0, t);
  EXPECT_TRUE(t.success);
  c.theta0 = kPi;
  c.d0 = 0.5;  // d < d0 is strict
  evaluate_reward(c, g, arm, kRadii, -1.0, t);
  EXPECT_EQ(t.position_bonus, 0.0);
  EXPECT_EQ(t.orientation_bonus, 0.0);
}

TEST(Reward, SelfCollisionComMeasureSkipsAdjacentLinks) {
  RewardConfig c;
  c.p_l = 0.5;
  c.d_l = 0.3;
  ArmState arm = straight_arm();  // CoMs 0.5 apart, non-adjacent pair 1.0 apart
  TaskGeometry g;
  g.base_size = 0.5;
  RewardTerms t;
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_NEAR(t.min_self_distance, 1.0, 1e-12);
  EXPECT_FALSE(t.self_collision_flag);
  EXPECT_EQ(t.self_collision, 0.0);
  // Adjacent CoMs 0.1 apart: still no self-collision.
  arm.link_com.col(1) = arm.link_com.col(0) + Eigen::Vector3d(0.1, 0, 0);
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_FALSE(t.self_collision_flag);
  // Link 2's CoM folded back to 0.2 from link 0's: collision.
  arm.link_com.col(2) = arm.link_com.col(0) + Eigen::Vector3d(0.2, 0, 0);
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_NEAR(t.min_self_distance, 0.2, 1e-12);
  EXPECT_TRUE(t.self_collision_flag);
  EXPECT_EQ(t.self_collision, -0.5);
}

TEST(Reward, SelfCollisionCapsuleMeasure) {
  RewardConfig c;
  c.p_l = 0.5;
  c.d_l = 0.05;  // clearance
  c.self_measure = CollisionMeasure::kCapsule;
  ArmState arm = straight_arm();
  // Link 2 folded down parallel to link 0 at 0.2 m: clearance 0.2 - 2·0.05 = 0.1.
  arm.link_proximal.col(2) = Eigen::Vector3d(0.2, 0, 1.5);
  arm.link_distal.col(2) = Eigen::Vector3d(0.2, 0, 1.0);
  TaskGeometry g;
  g.base_size = 0.5;
  RewardTerms t;
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_NEAR(t.min_self_distance, 0.1, 1e-12);
  EXPECT_FALSE(t.self_collision_flag);
  arm.link_proximal.col(2).x() = 0.14;
  arm.link_distal.col(2).x() = 0.14;  // clearance 0.04 < 0.05
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_NEAR(t.min_self_distance, 0.04, 1e-12);
  EXPECT_TRUE(t.self_collision_flag);
  EXPECT_EQ(t.self_collision, -0.5);
  // The CoM measure only looks at link_com (left straight here): no collision.
  c.self_measure = CollisionMeasure::kCom;
  c.d_l = 0.3;
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_NEAR(t.min_self_distance, 1.0, 1e-12);
  EXPECT_FALSE(t.self_collision_flag);
}

TEST(Reward, ObstacleBothMeasures) {
  RewardConfig c;
  c.p_ob = 0.5;
  c.d_ob = 0.3;
  ArmState arm = straight_arm();
  TaskGeometry g;
  g.base_size = 0.5;
  g.has_obstacle = true;
  g.obstacle = Eigen::Vector3d(0.25, 0, 1.1);  // near link 0 (CoM at z 1.25)
  RewardTerms t;
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_NEAR(t.min_obstacle_distance, std::hypot(0.25, 0.15), 1e-12);
  EXPECT_TRUE(t.obstacle_flag);
  EXPECT_EQ(t.obstacle, -0.5);
  c.obstacle_measure = CollisionMeasure::kCapsule;  // 0.25 - 0.05 - 0.1 = 0.1 < 0.3
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_NEAR(t.min_obstacle_distance, 0.1, 1e-12);
  EXPECT_TRUE(t.obstacle_flag);
  g.obstacle = Eigen::Vector3d(1.0, 0, 1.5);  // 1 m from the arm axis
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_FALSE(t.obstacle_flag);
  EXPECT_EQ(t.obstacle, 0.0);
  g.has_obstacle = false;
  g.obstacle = arm.link_com.col(0);
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_FALSE(t.obstacle_flag);
  EXPECT_TRUE(std::isinf(t.min_obstacle_distance));
}

TEST(Reward, BaseContact) {
  RewardConfig c;
  c.p_base = 0.7;
  ArmState arm = straight_arm();  // base cube of edge 1.6 reaches z = 0.8
  arm.base.position.setZero();
  TaskGeometry g;
  g.base_size = 1.6;
  RewardTerms t;
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_FALSE(t.base_contact_flag);
  // Link 2 swung down beside the base: its end enters the cube.
  arm.link_distal.col(2) = Eigen::Vector3d(0.5, 0, 0.7);
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_TRUE(t.base_contact_flag);
  EXPECT_EQ(t.base_contact, -0.7);
  // Link 0 (mounted on the base) never counts.
  arm = straight_arm();
  arm.link_proximal.col(0) = Eigen::Vector3d(0, 0, 0.5);
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_FALSE(t.base_contact_flag);
}

TEST(Reward, ConePenaltyOnlyNearTarget) {
  RewardConfig c;
  c.p_cone = 3.0;
  ArmState arm = straight_arm();
  TaskGeometry g;
  g.base_size = 0.5;
  // EE beside the target, 0.2 m off the axis: within h = 0.3 of it, outside the cone.
  g.target.position = arm.ee.position + Eigen::Vector3d(0.2, 0, 0);
  RewardTerms t;
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_TRUE(t.outside_cone_flag);
  EXPECT_EQ(t.cone, -3.0);
  // EE on the approach axis (target above it, axis -z): inside.
  g.target.position = arm.ee.position + Eigen::Vector3d(0, 0, 0.2);
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_FALSE(t.outside_cone_flag);
  // Far away (d >= activation distance): no penalty.
  g.target.position = arm.ee.position + Eigen::Vector3d(1.0, 0, 0);
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_FALSE(t.outside_cone_flag);
  c.cone.activation_distance = 2.0;
  evaluate_reward(c, g, arm, kRadii, -1, t);
  EXPECT_TRUE(t.outside_cone_flag);
}

TEST(Reward, SwitchedOffTermsAreZeroButFlagsStay) {
  RewardConfig c;  // every coefficient 0
  ArmState arm = straight_arm();
  arm.dq << 3, 3, 3;
  arm.link_com.col(2) = arm.link_com.col(0);  // self-collision
  TaskGeometry g;
  g.base_size = 0.5;
  g.has_obstacle = true;
  g.obstacle = arm.link_com.col(1);
  g.target.position = arm.ee.position + Eigen::Vector3d(0.05, 0, 0);
  RewardTerms t;
  evaluate_reward(c, g, arm, kRadii, 0.9, t);
  EXPECT_EQ(t.position, 0.0);
  EXPECT_EQ(t.orientation, 0.0);
  EXPECT_EQ(t.distance_change, 0.0);
  EXPECT_EQ(t.position_bonus, 0.0);
  EXPECT_EQ(t.orientation_bonus, 0.0);
  EXPECT_EQ(t.self_collision, 0.0);
  EXPECT_EQ(t.obstacle, 0.0);
  EXPECT_EQ(t.cone, 0.0);
  EXPECT_EQ(t.joint_velocity, 0.0);
  EXPECT_EQ(t.total, 0.0);
  EXPECT_TRUE(t.self_collision_flag);
  EXPECT_TRUE(t.obstacle_flag);
  EXPECT_TRUE(t.outside_cone_flag);
}

}  // namespace
}  // namespace freefloat::envs
