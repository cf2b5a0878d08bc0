// freefloat._core.Env and freefloat._core.EnvPool: envs::Env and
// envs::EnvPool with numpy in and out. Steps run with the GIL released.
#include "bindings.hpp"

#include "freefloat/envs/env_pool.hpp"

#include <memory>
#include <string>
#include <vector>

namespace freefloat::python {
namespace {

std::string action_shape_text(int rows, int cols) {
  std::string out = "(";
  if (rows > 0) out += std::to_string(rows) + ", ";
  out += std::to_string(cols) + (rows > 0 ? ")" : ",)");
  return out + ": one value in [-1, 1] per joint";
}

class PyEnv {
 public:
  explicit PyEnv(const envs::ScenarioConfig& scenario)
      : env_(scenario),
        obs_(env_.observation_size()),
        action_shape_(action_shape_text(0, env_.action_size())) {}

  py::tuple reset(std::uint64_t seed) {
    {
      py::gil_scoped_release unlocked;
      env_.reset(seed, obs_, info_);
    }
    return py::make_tuple(copy_to_numpy(obs_.data(), obs_.size()), info_dict(info_, keys_));
  }

  py::tuple step(py::handle action) {
    const auto a = float_array(action, {env_.action_size()}, "action", action_shape_.c_str());
    const Eigen::Map<const Eigen::VectorXf> mapped(a.data(), env_.action_size());
    {
      py::gil_scoped_release unlocked;
      env_.step(mapped, obs_, info_);
    }
    return py::make_tuple(copy_to_numpy(obs_.data(), obs_.size()), info_.reward, info_.terminated,
                          info_.truncated, info_dict(info_, keys_));
  }

  const envs::Env& env() const { return env_; }

 private:
  envs::Env env_;
  Eigen::VectorXf obs_;
  envs::StepInfo info_;
  InfoKeys keys_;
  std::string action_shape_;
};

// One numpy array per info field, each (num_envs,).
template <typename T, typename Field>
py::array_t<T> column(const std::vector<envs::StepInfo>& infos, Field field) {
  py::array_t<T> out(static_cast<py::ssize_t>(infos.size()));
  T* data = out.mutable_data();
  for (std::size_t i = 0; i < infos.size(); ++i) data[i] = static_cast<T>(field(infos[i]));
  return out;
}

class PyEnvPool {
 public:
  PyEnvPool(const envs::ScenarioConfig& scenario, int num_envs, int threads, std::uint64_t seed)
      : scenario_(scenario), num_envs_(num_envs), threads_(threads) {
    build(seed);
  }

  void reseed(std::uint64_t seed) { build(seed); }

  py::tuple reset() {
    {
      py::gil_scoped_release unlocked;
      pool_->reset();
    }
    return py::make_tuple(observations(pool_->observations()), py::dict());
  }

  py::tuple step(py::handle actions) {
    const auto a =
        float_array(actions, {num_envs_, pool_->action_size()}, "actions", action_shape_.c_str());
    const Eigen::Map<const envs::RowMatrixXf> mapped(a.data(), num_envs_, pool_->action_size());
    {
      py::gil_scoped_release unlocked;
      pool_->step(mapped);
    }
    py::array_t<float> rewards = copy_to_numpy(pool_->rewards().data(), num_envs_);
    return py::make_tuple(observations(pool_->observations()), rewards, flags(pool_->terminated()),
                          flags(pool_->truncated()), infos());
  }

  int size() const { return pool_->size(); }
  int threads() const { return pool_->threads(); }
  int observation_size() const { return pool_->observation_size(); }
  int action_size() const { return pool_->action_size(); }
  std::vector<std::string> observation_names() const { return pool_->observation_layout().names(); }
  std::int64_t episodes_done() const {
    std::int64_t total = 0;
    for (int i = 0; i < pool_->size(); ++i) total += pool_->episodes_done(i);
    return total;
  }
  std::int64_t diverged_episodes() const { return pool_->diverged_episodes(); }
  const envs::ScenarioConfig& scenario() const { return scenario_; }

 private:
  void build(std::uint64_t seed) {
    pool_ = std::make_unique<envs::EnvPool>(
        scenario_, envs::EnvPoolOptions{.num_envs = num_envs_, .threads = threads_, .seed = seed});
    action_shape_ = action_shape_text(num_envs_, pool_->action_size());
  }

  py::array_t<float> observations(const envs::RowMatrixXf& m) const {
    return copy_to_numpy(m.data(), m.rows(), m.cols());
  }

  static py::array_t<bool> flags(const std::vector<std::uint8_t>& v) {
    py::array_t<bool> out(static_cast<py::ssize_t>(v.size()));
    bool* data = out.mutable_data();
    for (std::size_t i = 0; i < v.size(); ++i) data[i] = v[i] != 0;
    return out;
  }

  py::dict infos() const {
    using I = envs::StepInfo;
    const std::vector<I>& v = pool_->infos();
    py::dict terms;
    terms["total"] = column<double>(v, [](const I& i) { return i.terms.total; });
    terms["position"] = column<double>(v, [](const I& i) { return i.terms.position; });
    terms["orientation"] = column<double>(v, [](const I& i) { return i.terms.orientation; });
    terms["position_bonus"] = column<double>(v, [](const I& i) { return i.terms.position_bonus; });
    terms["orientation_bonus"] =
        column<double>(v, [](const I& i) { return i.terms.orientation_bonus; });
    terms["self_collision"] = column<double>(v, [](const I& i) { return i.terms.self_collision; });
    terms["obstacle"] = column<double>(v, [](const I& i) { return i.terms.obstacle; });
    terms["joint_velocity"] = column<double>(v, [](const I& i) { return i.terms.joint_velocity; });
    py::dict out;
    out["final_observation"] = observations(pool_->final_observations());
    out["d"] = column<double>(v, [](const I& i) { return i.terms.d; });
    out["theta"] = column<double>(v, [](const I& i) { return i.terms.theta; });
    out["success"] = column<bool>(v, [](const I& i) { return i.terms.success; });
    out["success_and_avoid"] = column<bool>(v, [](const I& i) { return i.success_and_avoid; });
    out["self_collision"] = column<bool>(v, [](const I& i) { return i.terms.self_collision_flag; });
    out["obstacle_contact"] = column<bool>(v, [](const I& i) { return i.terms.obstacle_flag; });
    out["min_d"] = column<double>(v, [](const I& i) { return i.min_d; });
    out["min_theta"] = column<double>(v, [](const I& i) { return i.min_theta; });
    out["step"] = column<std::int32_t>(v, [](const I& i) { return i.step; });
    out["diverged"] = column<bool>(v, [](const I& i) { return i.diverged; });
    out["clamped_actions"] = column<std::int32_t>(v, [](const I& i) { return i.clamped_actions; });
    out["episode_seed"] = column<std::uint64_t>(v, [](const I& i) { return i.episode_seed; });
    out["reward_terms"] = std::move(terms);
    return out;
  }

  envs::ScenarioConfig scenario_;
  int num_envs_;
  int threads_;
  std::unique_ptr<envs::EnvPool> pool_;
  std::string action_shape_;
};

}  // namespace

void register_env(py::module_& m) {
  py::class_<PyEnv>(m, "Env", "One environment (use freefloat.make)")
      .def(py::init([](const std::string& scenario, const std::string& model,
                       const std::string& config, const std::string& overrides_json,
                       bool evaluation) {
             return std::make_unique<PyEnv>(
                 resolve_scenario(scenario, model, config, overrides_json, evaluation));
           }),
           py::arg("scenario"), py::arg("model"), py::arg("config"), py::arg("overrides_json"),
           py::arg("evaluation"))
      .def("reset", &PyEnv::reset, py::arg("seed"))
      .def("step", &PyEnv::step, py::arg("action"))
      .def_property_readonly("observation_size",
                             [](const PyEnv& e) { return e.env().observation_size(); })
      .def_property_readonly("action_size", [](const PyEnv& e) { return e.env().action_size(); })
      .def_property_readonly("observation_names",
                             [](const PyEnv& e) { return e.env().observation_layout().names(); })
      .def_property_readonly("scenario_name",
                             [](const PyEnv& e) { return e.env().scenario().name; })
      .def_property_readonly("model_name", [](const PyEnv& e) { return e.env().model().name; })
      .def_property_readonly("episode_steps",
                             [](const PyEnv& e) { return e.env().scenario().episode_steps; })
      .def_property_readonly("torque_limits", [](const PyEnv& e) {
        const auto limits = e.env().model().torque_limits();
        return std::vector<double>(limits.data(), limits.data() + limits.size());
      });
}

void register_env_pool(py::module_& m) {
  py::class_<PyEnvPool>(m, "EnvPool", "A batch of environments (use freefloat.EnvPool)")
      .def(
          py::init([](const std::string& scenario, const std::string& model,
                      const std::string& config, const std::string& overrides_json, bool evaluation,
                      int num_envs, int threads, std::uint64_t seed) {
            if (num_envs < 1) {
              throw py::value_error("num_envs must be at least 1, got " + std::to_string(num_envs));
            }
            if (threads < 1) {
              throw py::value_error("threads must be at least 1, got " + std::to_string(threads));
            }
            return std::make_unique<PyEnvPool>(
                resolve_scenario(scenario, model, config, overrides_json, evaluation), num_envs,
                threads, seed);
          }),
          py::arg("scenario"), py::arg("model"), py::arg("config"), py::arg("overrides_json"),
          py::arg("evaluation"), py::arg("num_envs"), py::arg("threads"), py::arg("seed"))
      .def("reseed", &PyEnvPool::reseed, py::arg("seed"))
      .def("reset", &PyEnvPool::reset)
      .def("step", &PyEnvPool::step, py::arg("actions"))
      .def_property_readonly("num_envs", &PyEnvPool::size)
      .def_property_readonly("threads", &PyEnvPool::threads)
      .def_property_readonly("observation_size", &PyEnvPool::observation_size)
      .def_property_readonly("action_size", &PyEnvPool::action_size)
      .def_property_readonly("observation_names", &PyEnvPool::observation_names)
      .def_property_readonly("episodes_done", &PyEnvPool::episodes_done)
      .def_property_readonly("diverged_episodes", &PyEnvPool::diverged_episodes)
      .def_property_readonly("scenario_name", [](const PyEnvPool& p) { return p.scenario().name; });
}

}  // namespace freefloat::python
