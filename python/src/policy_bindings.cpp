// freefloat._core.Policy, Controller and pull: policy snapshots for Python.
#include "bindings.hpp"

#include "freefloat/client/client.hpp"
#include "freefloat/envs/observation.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace freefloat::python {
namespace {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A snapshot with its policy and one workspace. Calls hold the GIL (they
// take microseconds), which is what makes the single workspace safe.
class PyPolicy {
 public:
  PyPolicy(policy::PolicySnapshot snapshot, std::string path)
      : snapshot_(std::move(snapshot)),
        policy_(snapshot_),
        workspace_(policy_.make_workspace()),
        path_(std::move(path)) {}

  enum class Output { kActions, kTorques, kDecisions };

  // obs: (observation_size,) or (N, observation_size) -> (action_size,) or (N, action_size).
  py::array_t<float> run(py::handle obs_value, Output output) {
    const py::array given = py::array::ensure(obs_value);
    const bool batch = given && given.ndim() == 2;
    const int d = policy_.observation_size();
    const int a = policy_.action_size();
    if (!batch) {
      const std::string expected = "(" + std::to_string(d) + ",) or (N, " + std::to_string(d) +
                                   ") (the snapshot's observation: " + std::to_string(d) +
                                   " values)";
      const auto o = float_array(obs_value, {d}, "observation", expected.c_str());
      const Eigen::Map<const Eigen::VectorXf> x(o.data(), d);
      py::array_t<float> out(a);
      Eigen::Map<Eigen::VectorXf> y(out.mutable_data(), a);
      if (output == Output::kActions) policy_.act(x, y, workspace_);
      if (output == Output::kTorques) policy_.torques(x, y, workspace_);
      if (output == Output::kDecisions) policy_.decide(x, y, workspace_);
      return out;
    }
    const py::ssize_t n = given.shape(0);
    const std::string expected = "(N, " + std::to_string(d) + ")";
    const auto o = float_array(obs_value, {n, d}, "observations", expected.c_str());
    // Row-major (N, D) is column-major (D, N): the batch path reads it in place.
    const Eigen::Map<const Eigen::MatrixXf> x(o.data(), d, n);
    py::array_t<float> out({n, static_cast<py::ssize_t>(a)});
    Eigen::Map<Eigen::MatrixXf> y(out.mutable_data(), a, n);
    if (output == Output::kActions) policy_.act_batch(x, y, workspace_);
    if (output == Output::kTorques) policy_.torques_batch(x, y, workspace_);
    if (output == Output::kDecisions) policy_.decide_batch(x, y, workspace_);
    return out;
  }

  py::dict metadata() const {
    const policy::SnapshotMetadata& m = snapshot_.metadata;
    py::dict out;
    out["model_name"] = m.model_name;
    out["scenario_name"] = m.scenario_name;
    out["policy_version"] = m.policy_version;
    out["training_step"] = m.training_step;
    out["env_steps"] = m.env_steps;
    out["config_hash"] = m.config_hash;
    out["run_id"] = m.run_id;
    out["created_unix_ms"] = m.created_unix_ms;
    out["decision_interval"] = snapshot_.decision_interval;
    out["path"] = path_;
    return out;
  }

  // The appended learning features the policy reads (docs/observation.md),
  // as make() keyword arguments: {"joint_sincos": bool, "orientation_error": bool}.
  py::dict observation_features() const {
    const envs::ObservationOptions o =
        envs::observation_options_of(snapshot_.metadata.observation_names);
    py::dict out;
    out["joint_sincos"] = o.joint_sincos;
    out["orientation_error"] = o.orientation_error;
    return out;
  }

  const policy::PolicySnapshot& snapshot() const { return snapshot_; }
  const policy::Policy& policy() const { return policy_; }

 private:
  policy::PolicySnapshot snapshot_;
  policy::Policy policy_;
  policy::PolicyWorkspace workspace_;
  std::string path_;
};

// Runs a policy through an episode: with a decision interval K > 1 the
// network decides every K-th call and its decision is held in between.
class PyController {
 public:
  explicit PyController(std::shared_ptr<PyPolicy> policy)
      : policy_(std::move(policy)),
        controller_(policy_->policy()),
        workspace_(policy_->policy().make_workspace(1)) {}

  void reset() { controller_.reset(); }

  py::array_t<float> act(py::handle obs_value, bool torques) {
    const int d = policy_->policy().observation_size();
    const int a = policy_->policy().action_size();
    const std::string expected = "(" + std::to_string(d) + ",)";
    const auto o = float_array(obs_value, {d}, "observation", expected.c_str());
    const Eigen::Map<const Eigen::VectorXf> x(o.data(), d);
    py::array_t<float> out(a);
    Eigen::Map<Eigen::VectorXf> y(out.mutable_data(), a);
    if (torques) {
      controller_.torques(x, y, workspace_);
    } else {
      controller_.act(x, y, workspace_);
    }
    return out;
  }

  bool decides_next() const { return controller_.decides_next(); }

 private:
  std::shared_ptr<PyPolicy> policy_;  // the Controller points into it
  policy::Controller controller_;
  policy::PolicyWorkspace workspace_;
};

}  // namespace

void register_policy(py::module_& m) {
  py::register_exception<policy::SnapshotError>(m, "SnapshotError", PyExc_ValueError);

  using Out = PyPolicy::Output;
  py::class_<PyPolicy, std::shared_ptr<PyPolicy>>(m, "Policy",
                                                  "A trained policy snapshot (freefloat.Policy)")
      .def_static(
          "load",
          [](const std::string& path) {
            return std::make_shared<PyPolicy>(policy::load_snapshot(path), path);
          },
          py::arg("path"))
      .def(
          "act", [](PyPolicy& p, py::handle obs) { return p.run(obs, Out::kActions); },
          py::arg("obs"))
      .def(
          "torques", [](PyPolicy& p, py::handle obs) { return p.run(obs, Out::kTorques); },
          py::arg("obs"))
      .def(
          "decide", [](PyPolicy& p, py::handle obs) { return p.run(obs, Out::kDecisions); },
          py::arg("obs"))
      .def("controller",
           [](const std::shared_ptr<PyPolicy>& p) { return std::make_unique<PyController>(p); })
      .def_property_readonly("observation_size",
                             [](const PyPolicy& p) { return p.policy().observation_size(); })
      .def_property_readonly("action_size",
                             [](const PyPolicy& p) { return p.policy().action_size(); })
      .def_property_readonly("decision_interval",
                             [](const PyPolicy& p) { return p.policy().decision_interval(); })
      .def_property_readonly(
          "observation_names",
          [](const PyPolicy& p) { return p.snapshot().metadata.observation_names; })
      .def_property_readonly("action_names",
                             [](const PyPolicy& p) { return p.snapshot().metadata.action_names; })
      .def_property_readonly("torque_limits",
                             [](const PyPolicy& p) {
                               const Eigen::VectorXf& l = p.policy().torque_limits();
                               return std::vector<float>(l.data(), l.data() + l.size());
                             })
      .def_property_readonly("metadata", &PyPolicy::metadata)
      .def_property_readonly("observation_features", &PyPolicy::observation_features);

  py::class_<PyController>(m, "Controller", "A policy run through one episode at a time")
      .def("reset", &PyController::reset)
      .def(
          "act", [](PyController& c, py::handle obs) { return c.act(obs, false); }, py::arg("obs"))
      .def(
          "torques", [](PyController& c, py::handle obs) { return c.act(obs, true); },
          py::arg("obs"))
      .def_property_readonly("decides_next", &PyController::decides_next);

  m.def(
      "pull",
      [](const std::string& requests_endpoint, const std::string& out, bool best,
         std::uint64_t version, double timeout_s) {
        if (!(timeout_s > 0) || !std::isfinite(timeout_s)) {
          throw py::value_error("timeout must be a positive number of seconds, got " +
                                std::to_string(timeout_s));
        }
        if (best && version != 0) {
          throw py::value_error("pass best=True or a version, not both");
        }
        py::gil_scoped_release unlocked;
        return client::pull_snapshot(
            requests_endpoint, out, {.version = version, .best = best}, {},
            std::chrono::milliseconds(static_cast<std::int64_t>(timeout_s * 1000.0)));
      },
      py::arg("requests_endpoint"), py::arg("out"), py::arg("best"), py::arg("version"),
      py::arg("timeout_s"));
}

}  // namespace freefloat::python
