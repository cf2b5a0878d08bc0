// The `freefloat._core` extension: C++ environments, env pools and policies
// for Python (docs/python.md). The package's __init__.py wraps them in the
// Gymnasium API; this file holds what the bindings share.
#include "bindings.hpp"

#include "freefloat/common/config.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/training/train_config.hpp"

#include <nlohmann/json.hpp>

#include <sstream>
#include <string>
#include <vector>

namespace freefloat::python {

envs::ScenarioConfig resolve_scenario(const std::string& scenario, const std::string& model,
                                      const std::string& config, const std::string& overrides_json,
                                      bool evaluation) {
  if (!scenario.empty() && !config.empty()) {
    throw std::invalid_argument("pass a scenario or a config, not both (scenario '" + scenario +
                                "', config '" + config + "')");
  }
  envs::ScenarioConfig s;
  if (!config.empty()) {
    s = training::load_train_config(config).scenario;
  } else if (!scenario.empty()) {
    s = envs::load_scenario(scenario);
  } else {
    throw std::invalid_argument(
        "no scenario: pass a scenario name (freefloat.scenarios() lists them) or config=FILE");
  }
  if (!model.empty()) {
    envs::apply_scenario_overrides(s, "model: " + nlohmann::json(model).dump(), "model=");
  }
  if (!overrides_json.empty() && overrides_json != "{}") {
    // JSON is YAML: the keyword arguments go through the scenario file's own
    // parser, so an unknown key or a bad value gets the same message.
    envs::apply_scenario_overrides(s, overrides_json, "make() keyword arguments");
  }
  if (evaluation) s = envs::evaluation_scenario(s);
  envs::validate_scenario(s, envs::scenario_model(s));
  return s;
}

namespace {

std::string shape_text(const py::array& a) {
  std::ostringstream out;
  out << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) out << (i ? ", " : "") << a.shape(i);
  out << (a.ndim() == 1 ? ",)" : ")");
  return out.str();
}

}  // namespace

py::array_t<float, py::array::c_style> float_array(py::handle value,
                                                   const std::vector<py::ssize_t>& shape,
                                                   const char* what, const char* expected) {
  py::array given = py::array::ensure(value);
  if (!given) {
    PyErr_Clear();
    throw py::type_error(std::string(what) + " must be an array of floats, got " +
                         py::str(py::type::handle_of(value)).cast<std::string>());
  }
  const char kind = given.dtype().kind();
  if (kind != 'f') {
    throw py::type_error(std::string(what) + " has dtype " +
                         py::str(given.dtype()).cast<std::string>() +
                         ": expected floating point (float32 or float64)");
  }
  bool same = given.ndim() == static_cast<py::ssize_t>(shape.size());
  for (std::size_t i = 0; same && i < shape.size(); ++i) {
    same = given.shape(static_cast<py::ssize_t>(i)) == shape[i];
  }
  if (!same) {
    throw py::value_error(std::string(what) + " has shape " + shape_text(given) + ", expected " +
                          expected);
  }
  return py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(given);
}

py::array_t<float> copy_to_numpy(const float* data, py::ssize_t size) {
  py::array_t<float> out(size);
  std::copy(data, data + size, out.mutable_data());
  return out;
}

py::array_t<float> copy_to_numpy(const float* data, py::ssize_t rows, py::ssize_t cols) {
  py::array_t<float> out({rows, cols});
  std::copy(data, data + rows * cols, out.mutable_data());
  return out;
}

InfoKeys::InfoKeys()
    : d("d"),
      theta("theta"),
      success("success"),
      self_collision("self_collision"),
      base_contact("base_contact"),
      obstacle_contact("obstacle_contact"),
      outside_cone("outside_cone"),
      min_self_distance("min_self_distance"),
      min_obstacle_distance("min_obstacle_distance"),
      step("step"),
      diverged("diverged"),
      physics_substeps("physics_substeps"),
      clamped_actions("clamped_actions"),
      episode_seed("episode_seed"),
      reset_redraws("reset_redraws"),
      min_d("min_d"),
      min_theta("min_theta"),
      obstacle_contact_in_episode("obstacle_contact_in_episode"),
      self_collision_in_episode("self_collision_in_episode"),
      success_and_avoid("success_and_avoid"),
      reward_terms("reward_terms"),
      position("position"),
      orientation("orientation"),
      distance_change("distance_change"),
      orientation_change("orientation_change"),
      position_bonus("position_bonus"),
      orientation_bonus("orientation_bonus"),
      self_collision_penalty("self_collision"),
      base_contact_penalty("base_contact"),
      obstacle_penalty("obstacle"),
      cone_penalty("cone"),
      joint_velocity("joint_velocity"),
      total("total") {}

py::dict info_dict(const envs::StepInfo& info, const InfoKeys& k) {
  const envs::RewardTerms& t = info.terms;
  py::dict terms;
  terms[k.position] = t.position;
  terms[k.orientation] = t.orientation;
  terms[k.distance_change] = t.distance_change;
  terms[k.orientation_change] = t.orientation_change;
  terms[k.position_bonus] = t.position_bonus;
  terms[k.orientation_bonus] = t.orientation_bonus;
  terms[k.self_collision_penalty] = t.self_collision;
  terms[k.base_contact_penalty] = t.base_contact;
  terms[k.obstacle_penalty] = t.obstacle;
  terms[k.cone_penalty] = t.cone;
  terms[k.joint_velocity] = t.joint_velocity;
  terms[k.total] = t.total;
  py::dict out;
  out[k.d] = t.d;
  out[k.theta] = t.theta;
  out[k.success] = t.success;
  out[k.self_collision] = t.self_collision_flag;
  out[k.base_contact] = t.base_contact_flag;
  out[k.obstacle_contact] = t.obstacle_flag;
  out[k.outside_cone] = t.outside_cone_flag;
  out[k.min_self_distance] = t.min_self_distance;
  out[k.min_obstacle_distance] = t.min_obstacle_distance;
  out[k.step] = info.step;
  out[k.diverged] = info.diverged;
  out[k.physics_substeps] = info.physics_substeps;
  out[k.clamped_actions] = info.clamped_actions;
  out[k.episode_seed] = info.episode_seed;
  out[k.reset_redraws] = info.reset_redraws;
  out[k.min_d] = info.min_d;
  out[k.min_theta] = info.min_theta;
  out[k.obstacle_contact_in_episode] = info.obstacle_contact_in_episode;
  out[k.self_collision_in_episode] = info.self_collision_in_episode;
  out[k.success_and_avoid] = info.success_and_avoid;
  out[k.reward_terms] = std::move(terms);
  return out;
}

}  // namespace freefloat::python

PYBIND11_MODULE(_core, m) {
  namespace py = pybind11;
  namespace ff = freefloat;
  m.doc() =
      "C++ core of the freefloat package: free-floating manipulator environments, env pools "
      "and policy snapshots (use the `freefloat` package, not this module)";
  m.attr("__version__") = FREEFLOAT_VERSION;
  // Bad configs (a scenario file, a config, a keyword) are the user's input:
  // ValueError, with the message that names the key and the value.
  py::register_local_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ff::common::ConfigError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  m.def("derive_seed", &ff::common::derive_seed, py::arg("base"), py::arg("stream"),
        "The seed of stream `stream` under `base`, as every freefloat tool derives them: "
        "evaluation suite episode i has seed derive_seed(suite_seed, i)");
  m.def("scenarios", &ff::envs::builtin_scenario_names, "The built-in scenario names");
  ff::python::register_env(m);
  ff::python::register_env_pool(m);
  ff::python::register_policy(m);
}
