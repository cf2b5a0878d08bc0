#include "freefloat/envs/rollout.hpp"

#include "chain.hpp"
#include "freefloat/common/random.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace freefloat::envs {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

bool blank(std::string_view s) { return s.find_first_not_of(" \t\r\n") == std::string_view::npos; }

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return cells;
}

// Appends rather than `"'" + std::string(...)`, on which GCC 12 warns falsely (-Wrestrict).
std::string quote(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 2);
  out += '\'';
  out.append(s);
  out += '\'';
  return out;
}

std::string g17(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string expected_header(int n) {
  std::string h = "t";
  for (int j = 1; j <= n; ++j) h += ",u" + std::to_string(j);
  return h;
}

}  // namespace

TorqueTable parse_torque_csv(std::string_view text, const std::string& source,
                             const ModelDescription& model, double control_dt) {
  const int n = model.joint_count();
  const JointVector limits = model.torque_limits();
  const std::string header = expected_header(n);
  auto fail = [&](int line, int column, const std::string& msg) -> void {
    std::string where = source + ": line " + std::to_string(line);
    if (column > 0) where += ", column " + std::to_string(column);
    throw CsvError(where + ": " + msg);
  };
  if (blank(text)) {
    fail(1, 0,
         "empty file; expected the header '" + header + "' (model '" + model.name +
             "', spec §7) and one row per control step");
  }
  TorqueTable table;
  std::size_t pos = 0;
  int line_no = 0;
  bool seen_header = false;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view raw = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    const std::string_view line = trim(raw);
    if (line.empty()) {
      // Only trailing blank lines are tolerated (an editor's final newline).
      if (blank(text.substr(std::min(pos, text.size())))) break;
      fail(line_no, 0, "blank line inside the data; remove it");
    }
    const std::vector<std::string_view> cells = split(line);
    if (!seen_header) {
      std::vector<std::string_view> want = split(header);
      if (cells != want) {
        fail(line_no, 0,
             "wrong header " + quote(line) + "; model '" + model.name + "' has " +
                 std::to_string(n) + " joints, expected '" + header + "'");
      }
      seen_header = true;
      continue;
    }
    if (static_cast<int>(cells.size()) != n + 1) {
      fail(line_no, 0,
           std::to_string(cells.size()) + " columns, expected " + std::to_string(n + 1) + " (" +
               header + ")");
    }
    double values[kMaxJoints + 1];
    for (int c = 0; c <= n; ++c) {
      const std::string_view cell = cells[c];
      double v = 0.0;
      const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
      if (cell.empty() || ec != std::errc() || ptr != cell.data() + cell.size()) {
        fail(line_no, c + 1, quote(cell) + " is not a number");
      }
      if (!std::isfinite(v)) fail(line_no, c + 1, quote(cell) + " is not finite");
      values[c] = v;
    }
    if (!table.t.empty()) {
      const double prev = table.t.back();
      if (!(values[0] > prev)) {
        fail(line_no, 1,
             "t = " + g17(values[0]) + " does not increase (previous row: " + g17(prev) + ")");
      }
      const double spacing = values[0] - prev;
      if (std::abs(spacing - control_dt) > 1e-3 * control_dt) {
        fail(line_no, 1,
             "t advances by " + g17(spacing) + " s but the control step is " + g17(control_dt) +
                 " s (one row per control step; pass --dt to change it)");
      }
    }
    JointVector u(n);
    for (int j = 0; j < n; ++j) {
      u[j] = values[j + 1];
      // A relative slack of 1e-12 admits limits written with round-off.
      if (std::abs(u[j]) > limits[j] * (1.0 + 1e-12)) {
        std::ostringstream msg;
        msg << "u" << j + 1 << " = " << g17(u[j]) << " N·m exceeds the torque limit of joint "
            << j + 1 << ", ±" << g17(limits[j]) << " N·m (model '" << model.name
            << "'); torques are refused, not clipped";
        fail(line_no, j + 2, msg.str());
      }
    }
    table.t.push_back(values[0]);
    table.u.push_back(u);
  }
  if (table.t.empty()) {
    fail(line_no + 1, 0, "no data rows after the header; expected one row per control step");
  }
  return table;
}

TorqueTable read_torque_csv(const std::string& path, const ModelDescription& model,
                            double control_dt) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw CsvError(path + ": cannot open the torque file (does it exist and is it readable?)");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_torque_csv(text.str(), path, model, control_dt);
}

std::string torque_csv(const TorqueTable& table) {
  const int n = table.u.empty() ? 0 : static_cast<int>(table.u.front().size());
  std::string out = expected_header(n) + "\n";
  for (std::size_t k = 0; k < table.t.size(); ++k) {
    out += g17(table.t[k]);
    for (int j = 0; j < n; ++j) {
      out += ',';
      out += g17(table.u[k][j]);
    }
    out += "\n";
  }
  return out;
}

std::string rollout_csv_header(int n) {
  std::string h = "t,base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz";
  for (int j = 1; j <= n; ++j) h += ",q" + std::to_string(j);
  for (int j = 1; j <= n; ++j) h += ",dq" + std::to_string(j);
  h += ",ee_x,ee_y,ee_z,ee_qw,ee_qx,ee_qy,ee_qz,px,py,pz,lx,ly,lz";
  return h;
}

void append_rollout_row(const ArmState& s, double t, std::string& out) {
  char buf[32];
  auto put = [&](double v, bool first = false) {
    const int len = std::snprintf(buf, sizeof buf, first ? "%.17g" : ",%.17g", v);
    out.append(buf, static_cast<std::size_t>(len));
  };
  // The readout keeps w >= 0 already (spec §1: q and -q are one orientation).
  put(t, true);
  put(s.base.position.x()), put(s.base.position.y()), put(s.base.position.z());
  put(s.base.orientation.w()), put(s.base.orientation.x()), put(s.base.orientation.y()),
      put(s.base.orientation.z());
  for (int j = 0; j < s.q.size(); ++j) put(s.q[j]);
  for (int j = 0; j < s.dq.size(); ++j) put(s.dq[j]);
  put(s.ee.position.x()), put(s.ee.position.y()), put(s.ee.position.z());
  put(s.ee.orientation.w()), put(s.ee.orientation.x()), put(s.ee.orientation.y()),
      put(s.ee.orientation.z());
  for (int i = 0; i < 3; ++i) put(s.linear_momentum[i]);
  for (int i = 0; i < 3; ++i) put(s.angular_momentum[i]);
}

std::string rollout_csv(Physics& physics, const TorqueTable& table) {
  const double dt = physics.options().control_dt;
  const double t0 = table.t.empty() ? 0.0 : table.t.front();
  std::string out = rollout_csv_header(physics.joint_count()) + "\n";
  out.reserve(out.size() + (table.t.size() + 1) * 64 * (8 + 2 * physics.joint_count()));
  ArmState s;
  physics.read_state(s);
  append_rollout_row(s, t0, out);
  out += '\n';
  for (std::size_t k = 0; k < table.u.size(); ++k) {
    physics.step(table.u[k]);
    if (physics.diverged()) {
      throw std::runtime_error("rollout: torque row " + std::to_string(k + 1) +
                               " (t = " + g17(table.t[k]) + "): " + physics.divergence_message() +
                               " (e.g. --substeps)");
    }
    physics.read_state(s);
    append_rollout_row(s, t0 + static_cast<double>(k + 1) * dt, out);
    out += '\n';
  }
  return out;
}

TorqueTable moderate_torques(const ModelDescription& model, std::uint64_t seed, int steps,
                             double control_dt, double peak_rate) {
  const detail::Chain chain = detail::build_chain(model);
  const int n = chain.joint_count;
  const JointVector limits = model.torque_limits();
  // Home inertia about each joint axis of everything distal to it.
  ArmState home;
  forward_kinematics(model, Pose{}, JointVector::Zero(n), home);
  JointVector amp(n);
  for (int j = 0; j < n; ++j) {
    const int k0 = chain.part_of_joint[j];
    const Eigen::Vector3d a = chain.axis[k0];
    const Eigen::Vector3d p = home.link_proximal.col(k0 - 1);
    double inertia = 0.0;
    for (int k = k0; k < chain.part_count; ++k) {
      const LinkDescription& link = model.links[k - 1];
      const Eigen::Vector3d r = home.link_com.col(k - 1) - p;
      inertia += a.dot(link.inertia.asDiagonal() * a) + link.mass * r.cross(a).squaredNorm();
    }
    amp[j] = std::min(0.8 * limits[j], 10.0 * inertia);
  }
  common::Rng rng(seed);
  JointVector f1(n), f2(n), p1(n), p2(n);
  for (int j = 0; j < n; ++j) {
    f1[j] = rng.uniform(0.1, 0.3);
    f2[j] = rng.uniform(0.3, 0.8);
    p1[j] = rng.uniform(0.0, 2.0 * std::numbers::pi);
    p2[j] = rng.uniform(0.0, 2.0 * std::numbers::pi);
  }
  const auto build = [&](double scale) {
    TorqueTable table;
    for (int k = 0; k < steps; ++k) {
      const double t = k * control_dt;
      JointVector u(n);
      for (int j = 0; j < n; ++j) {
        u[j] = scale * amp[j] *
               (0.6 * std::sin(2.0 * std::numbers::pi * f1[j] * t + p1[j]) +
                0.4 * std::sin(2.0 * std::numbers::pi * f2[j] * t + p2[j]));
      }
      table.t.push_back(t);
      table.u.push_back(u);
    }
    return table;
  };
  // The inertia rule alone lets a light arm on a light base go far faster
  // (ffsm3: 21 rad/s, the joints' reactions swing the links before them), so
  // the profile is simulated once at the default preset and scaled down
  // until its peak joint rate is within 5 % of peak_rate (rates scale about
  // linearly with the torque; a few rounds settle it). Profiles already
  // below are left as they are (ffsm6: 8-9.8 rad/s).
  double scale = 1.0;
  TorqueTable table = build(scale);
  PhysicsOptions o;
  o.control_dt = control_dt;
  for (int round = 0; round < 8; ++round) {
    Physics sim(model, o);
    ArmState s;
    double peak = 0.0;
    for (const JointVector& u : table.u) {
      sim.step(u);
      if (sim.diverged()) break;
      sim.read_state(s);
      peak = std::max(peak, s.dq.cwiseAbs().maxCoeff());
    }
    if (!sim.diverged() && peak <= 1.05 * peak_rate) break;
    scale *= sim.diverged() ? 0.5 : peak_rate / peak;
    table = build(scale);
  }
  return table;
}

}  // namespace freefloat::envs
