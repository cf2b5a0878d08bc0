#include "freefloat/envs/reward.hpp"
#include "freefloat/common/units.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace freefloat::envs {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double point_box_distance(const Eigen::Vector3d& local, double half) {
  const Eigen::Vector3d outside = (local.cwiseAbs().array() - half).cwiseMax(0.0).matrix();
  return outside.norm();
}

}  // namespace

double orientation_error(const Eigen::Quaterniond& target, const Eigen::Quaterniond& ee) {
  // Re(ξ_T ⊗ ξ_e*) is the 4-vector dot product; |·| makes q and -q equal (eq. 4.41).
  const double norms = target.coeffs().norm() * ee.coeffs().norm();
  const double w = std::min(1.0, std::abs(target.coeffs().dot(ee.coeffs())) / norms);
  return 2.0 * std::acos(w);
}

Eigen::Vector3d orientation_error_vector(const Eigen::Quaterniond& target,
                                         const Eigen::Quaterniond& ee) {
  Eigen::Quaterniond delta = target * ee.conjugate();
  if (delta.w() < 0.0) delta.coeffs() = -delta.coeffs();  // q and -q: the short way round
  const Eigen::AngleAxisd error(delta);
  return error.angle() * error.axis();
}

bool inside_cone(const ConeConfig& cone, const Pose& target, const Eigen::Vector3d& point) {
  const Eigen::Vector3d axis = target.orientation * cone.axis.normalized();
  const Eigen::Vector3d v = point - target.position;
  // s = distance from the apex along the axis; eq. 4.49's z is h - s.
  const double s = v.dot(axis);
  if (s < 0.0 || s > cone.height) return false;
  const double radial_sq = std::max(0.0, v.squaredNorm() - s * s);
  const double ratio = cone.radius / cone.height;
  return radial_sq <= s * s * ratio * ratio;
}

double segment_distance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                        const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  // Closest points of two segments (Ericson, Real-Time Collision Detection §5.1.9).
  const Eigen::Vector3d d1 = p1 - p0;
  const Eigen::Vector3d d2 = q1 - q0;
  const Eigen::Vector3d r = p0 - q0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  constexpr double kEps = 1e-12;
  double s = 0.0;
  double t = 0.0;
  if (a <= kEps && e <= kEps) return r.norm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + d1 * s) - (q0 + d2 * t)).norm();
}

double segment_box_distance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Pose& box,
                            double edge) {
  const Eigen::Quaterniond inv = box.orientation.conjugate();
  const Eigen::Vector3d a = inv * (p0 - box.position);
  const Eigen::Vector3d b = inv * (p1 - box.position);
  const double half = 0.5 * edge;
  // The distance to a convex set is convex along a line: golden-section search
  // on t in [0, 1] converges to the minimum (to ~1e-9 of the length here).
  constexpr double kPhi = 0.6180339887498949;
  double lo = 0.0;
  double hi = 1.0;
  double x1 = hi - kPhi * (hi - lo);
  double x2 = lo + kPhi * (hi - lo);
  double f1 = point_box_distance(a + x1 * (b - a), half);
  double f2 = point_box_distance(a + x2 * (b - a), half);
  for (int it = 0; it < 40; ++it) {
    if (f1 <= f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - kPhi * (hi - lo);
      f1 = point_box_distance(a + x1 * (b - a), half);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + kPhi * (hi - lo);
      f2 = point_box_distance(a + x2 * (b - a), half);
    }
  }
  return std::min({f1, f2, point_box_distance(a, half), point_box_distance(b, half)});
}

double min_self_distance(CollisionMeasure measure, const ArmState& arm, const double* radii) {
  double best = kInf;
  for (int i = 0; i < arm.link_count; ++i) {
    for (int j = i + 2; j < arm.link_count; ++j) {  // adjacent links always touch at their joint
      double dist = 0.0;
      if (measure == CollisionMeasure::kCom) {
        dist = (arm.link_com.col(i) - arm.link_com.col(j)).norm();
      } else {
        dist = segment_distance(arm.link_proximal.col(i), arm.link_distal.col(i),
                                arm.link_proximal.col(j), arm.link_distal.col(j)) -
               radii[i] - radii[j];
      }
      best = std::min(best, dist);
    }
  }
  return best;
}

double min_obstacle_distance(CollisionMeasure measure, const ArmState& arm, const double* radii,
                             const Eigen::Vector3d& centre, double obstacle_radius) {
  double best = kInf;
  for (int i = 0; i < arm.link_count; ++i) {
    double dist = 0.0;
    if (measure == CollisionMeasure::kCom) {
      dist = (arm.link_com.col(i) - centre).norm();
    } else {
      dist = segment_distance(arm.link_proximal.col(i), arm.link_distal.col(i), centre, centre) -
             radii[i] - obstacle_radius;
    }
    best = std::min(best, dist);
  }
  return best;
}

double min_base_clearance(const ArmState& arm, const double* radii, double base_size) {
  double best = kInf;
  // Link 0 is mounted on the base's top face and touches it by construction.
  for (int i = 1; i < arm.link_count; ++i) {
    const double dist = segment_box_distance(arm.link_proximal.col(i), arm.link_distal.col(i),
                                             arm.base, base_size) -
                        radii[i];
    best = std::min(best, dist);
  }
  return best;
}

void evaluate_goal_terms(const RewardConfig& c, const Pose& target, const Pose& ee,
                         double previous_d, RewardTerms& out) {
  evaluate_goal_terms(c, target, ee, previous_d, -1.0, out);
}

void evaluate_goal_terms(const RewardConfig& c, const Pose& target, const Pose& ee,
                         double previous_d, double previous_theta, RewardTerms& out) {
  out.d = (target.position - ee.position).norm();
  out.theta = orientation_error(target.orientation, ee.orientation);

  out.position = -c.k_d * out.d;
  out.orientation = -c.k_theta * out.theta * common::kDegPerRad;
  out.distance_change = previous_d >= 0.0 ? -c.k_dd * (c.shaping_gamma * out.d - previous_d) : 0.0;
  out.orientation_change =
      previous_theta >= 0.0
          ? -c.k_dtheta * common::kDegPerRad * (c.shaping_gamma * out.theta - previous_theta)
          : 0.0;

  const bool near = out.d < c.d0;
  const bool aligned = out.theta < c.theta0;
  out.position_bonus = near ? c.r_d : 0.0;
  out.orientation_bonus = (near && aligned) ? c.r_theta : 0.0;

  const double activation =
      c.cone.activation_distance < 0.0 ? c.cone.height : c.cone.activation_distance;
  out.outside_cone_flag = out.d < activation && !inside_cone(c.cone, target, ee.position);
  out.cone = out.outside_cone_flag ? -c.p_cone : 0.0;
  out.success = near && (!c.success_needs_orientation || aligned);
}

double goal_reward(const RewardTerms& t) {
  return t.position + t.orientation + t.distance_change + t.orientation_change + t.position_bonus +
         t.orientation_bonus + t.cone;
}

void evaluate_reward(const RewardConfig& c, const TaskGeometry& g, const ArmState& arm,
                     const double* radii, double previous_d, RewardTerms& out) {
  evaluate_reward(c, g, arm, radii, previous_d, -1.0, out);
}

void evaluate_reward(const RewardConfig& c, const TaskGeometry& g, const ArmState& arm,
                     const double* radii, double previous_d, double previous_theta,
                     RewardTerms& out) {
  out = RewardTerms{};
  evaluate_goal_terms(c, g.target, arm.ee, previous_d, previous_theta, out);

  out.min_self_distance = min_self_distance(c.self_measure, arm, radii);
  out.self_collision_flag = out.min_self_distance < c.d_l;
  out.self_collision = out.self_collision_flag ? -c.p_l : 0.0;

  out.base_contact_flag = min_base_clearance(arm, radii, g.base_size) < c.base_margin;
  out.base_contact = out.base_contact_flag ? -c.p_base : 0.0;

  out.min_obstacle_distance = g.has_obstacle ? min_obstacle_distance(c.obstacle_measure, arm, radii,
                                                                     g.obstacle, g.obstacle_radius)
                                             : kInf;
  out.obstacle_flag = g.has_obstacle && out.min_obstacle_distance < c.d_ob;
  out.obstacle = out.obstacle_flag ? -c.p_ob : 0.0;

  double rate_sq = 0.0;
  for (Eigen::Index i = 0; i < arm.dq.size(); ++i) rate_sq += arm.dq[i] * arm.dq[i];
  out.joint_velocity = -c.p_j * rate_sq;

  out.total =
      goal_reward(out) + out.self_collision + out.base_contact + out.obstacle + out.joint_velocity;
}

}  // namespace freefloat::envs
