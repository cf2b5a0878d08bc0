#include "freefloat/actors/nstep.hpp"

#include <cstring>
#include <stdexcept>
#include <string>

namespace freefloat::actors {

NStepAccumulator::NStepAccumulator(int obs_dim, int act_dim, int n, double gamma)
    : obs_dim_(obs_dim), act_dim_(act_dim), n_(n), gamma_(gamma) {
  if (obs_dim <= 0 || act_dim <= 0 || n < 1 || !(gamma >= 0 && gamma <= 1)) {
    throw std::invalid_argument(
        "NStepAccumulator: need obs_dim, act_dim, n >= 1 and 0 <= gamma <= 1; got obs_dim=" +
        std::to_string(obs_dim) + " act_dim=" + std::to_string(act_dim) +
        " n=" + std::to_string(n) + " gamma=" + std::to_string(gamma));
  }
  obs_.assign(static_cast<std::size_t>(n) * obs_dim, 0.0f);
  act_.assign(static_cast<std::size_t>(n) * act_dim, 0.0f);
  rewards_.assign(static_cast<std::size_t>(n), 0.0);
  steps_.assign(static_cast<std::size_t>(n), 1);
}

void NStepAccumulator::store(const float* obs, const float* action, float reward) {
  const int s = slot(count_);
  std::memcpy(obs_.data() + static_cast<std::ptrdiff_t>(s) * obs_dim_, obs,
              sizeof(float) * obs_dim_);
  std::memcpy(act_.data() + static_cast<std::ptrdiff_t>(s) * act_dim_, action,
              sizeof(float) * act_dim_);
  rewards_[static_cast<std::size_t>(s)] = reward;
  ++count_;
}

}  // namespace freefloat::actors
