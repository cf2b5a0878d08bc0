// Private to the Python extension: what its binding files share.
#pragma once

#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>  // in every binding file: type casters must agree across them

#include <string>

namespace freefloat::python {

namespace py = pybind11;

void register_env(py::module_& m);
void register_env_pool(py::module_& m);
void register_policy(py::module_& m);

// The scenario make() asks for: a named scenario (or file) or a training
// config's scenario, then the model, then the JSON override object, then
// the evaluation switch (training-only starts cleared); validated. Errors
// are std::invalid_argument or common::ConfigError naming what is wrong.
envs::ScenarioConfig resolve_scenario(const std::string& scenario, const std::string& model,
                                      const std::string& config, const std::string& overrides_json,
                                      bool evaluation);

// `value` as a C-contiguous float32 array of exactly `shape`: a float64 (or
// float16) array or a list is converted, anything that is not floating
// point is a TypeError and a wrong shape a ValueError, each naming `what`,
// what was given and what is expected.
py::array_t<float, py::array::c_style> float_array(py::handle value,
                                                   const std::vector<py::ssize_t>& shape,
                                                   const char* what, const char* expected);

// A new float32 numpy array holding a copy of `size` values.
py::array_t<float> copy_to_numpy(const float* data, py::ssize_t size);
py::array_t<float> copy_to_numpy(const float* data, py::ssize_t rows, py::ssize_t cols);

// The names an info dict uses, made once per env so a step does not build
// ~30 Python strings (docs/python.md lists them).
struct InfoKeys {
  InfoKeys();
  py::str d, theta, success, self_collision, base_contact, obstacle_contact, outside_cone,
      min_self_distance, min_obstacle_distance, step, diverged, physics_substeps, clamped_actions,
      episode_seed, reset_redraws, min_d, min_theta, obstacle_contact_in_episode,
      self_collision_in_episode, success_and_avoid, reward_terms;
  py::str position, orientation, distance_change, orientation_change, position_bonus,
      orientation_bonus, self_collision_penalty, base_contact_penalty, obstacle_penalty,
      cone_penalty, joint_velocity, total;
};

py::dict info_dict(const envs::StepInfo& info, const InfoKeys& keys);

}  // namespace freefloat::python
