// Exploration noise added to the actor's actions (spec §6, Table 4.1 "random
// process N"). One object per environment, each seeded on its own stream
// (e.g. derive_seed(run_seed, env_index)), so runs are reproducible for any
// number of envs. Actions are in [-1, 1]; callers clip after adding.
#pragma once

#include <freefloat/common/random.hpp>

#include <cstdint>
#include <vector>

namespace freefloat::actors {

class ExplorationNoise {
 public:
  virtual ~ExplorationNoise() = default;
  // Called at every episode start (OU restarts from its mean).
  virtual void reset() = 0;
  // Writes one noise vector of the action dimension into out.
  virtual void sample(float* out) = 0;
  virtual int dim() const = 0;
};

// Independent N(0, sigma^2) per action element and step.
class GaussianNoise final : public ExplorationNoise {
 public:
  GaussianNoise(int dim, double sigma, std::uint64_t seed);
  void reset() override {}
  void sample(float* out) override;
  int dim() const override { return dim_; }

 private:
  int dim_;
  double sigma_;
  common::Rng rng_;
};

// Ornstein-Uhlenbeck process, as in Lillicrap et al. (theta 0.15, sigma 0.2):
// x += theta * (mu - x) * dt + sigma * sqrt(dt) * N(0, 1).
class OrnsteinUhlenbeckNoise final : public ExplorationNoise {
 public:
  OrnsteinUhlenbeckNoise(int dim, double theta, double sigma, double dt, std::uint64_t seed,
                         double mu = 0.0);
  void reset() override;
  void sample(float* out) override;
  int dim() const override { return dim_; }

 private:
  int dim_;
  double theta_, sigma_, dt_, mu_;
  std::vector<double> x_;
  common::Rng rng_;
};

}  // namespace freefloat::actors
