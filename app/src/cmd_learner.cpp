// `freefloat bench learner`: DDPG/TD3 update throughput (docs/performance.md).
#include "commands.hpp"

#include <freefloat/common/random.hpp>
#include <freefloat/learner/backend.hpp>
#include <freefloat/learner/ddpg.hpp>
#include <freefloat/learner/replay.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <ctime>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::app {

namespace {

struct LearnerBenchArgs {
  int obs_dim = 32;
  int act_dim = 6;
  int batch = 128;
  int threads = 1;
  double seconds = 5.0;
  std::int64_t capacity = 50000;
  std::string algorithm = "ddpg";
  bool prioritized = false;
  std::vector<int> hidden = {400, 300};
  std::uint64_t seed = 1;
};

void run_learner_bench(const LearnerBenchArgs& a) {
  learner::LearnerOptions o;
  o.hidden = a.hidden;
  o.batch_size = a.batch;
  o.threads = a.threads;
  o.replay_capacity = a.capacity;
  o.prioritized_replay = a.prioritized;
  o.algorithm = a.algorithm == "td3" ? learner::Algorithm::kTd3 : learner::Algorithm::kDdpg;
  o.seed = a.seed;
  learner::Ddpg ddpg(a.obs_dim, a.act_dim, o);

  learner::ReplayOptions ro;
  ro.capacity = a.capacity;
  ro.prioritized = a.prioritized;
  learner::ReplayBuffer replay(a.obs_dim, a.act_dim, ro);
  // A full buffer of random transitions: sampling then touches the whole
  // capacity, as it does in a long run.
  common::Rng rng(common::derive_seed(a.seed, 99));
  std::vector<float> s(static_cast<std::size_t>(a.obs_dim)), s2(s.size()),
      act(static_cast<std::size_t>(a.act_dim));
  for (std::int64_t i = 0; i < a.capacity; ++i) {
    for (auto& v : s) v = static_cast<float>(rng.normal());
    for (auto& v : s2) v = static_cast<float>(rng.normal());
    for (auto& v : act) v = static_cast<float>(rng.uniform(-1, 1));
    replay.add(s.data(), act.data(), static_cast<float>(rng.normal()), s2.data(),
               rng.uniform() < 0.01 ? 0.0f : 0.99f);
  }

  using Clock = std::chrono::steady_clock;
  // Warm-up: page in buffers, settle clocks and the thread team.
  const auto warm_end = Clock::now() + std::chrono::duration<double>(std::min(1.0, a.seconds / 5));
  while (Clock::now() < warm_end) ddpg.update_from(replay);

  // Process CPU time beside wall time: on a loaded machine, updates per CPU
  // second of a 1-thread run estimates the unloaded rate (docs/performance.md).
  auto cpu_now = [] { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; };
  std::int64_t n = 0;
  double loss = 0.0;
  const double cpu0 = cpu_now();
  const auto t0 = Clock::now();
  const auto end = t0 + std::chrono::duration<double>(a.seconds);
  auto now = t0;
  while (now < end) {
    loss = ddpg.update_from(replay).critic_loss;
    ++n;
    now = Clock::now();
  }
  const double dt = std::chrono::duration<double>(now - t0).count();
  const double cpu = cpu_now() - cpu0;

  nlohmann::json j;
  j["bench"] = "learner";
  j["impl"] = "freefloat";
  j["algorithm"] = a.algorithm;
  j["obs_dim"] = a.obs_dim;
  j["act_dim"] = a.act_dim;
  j["batch"] = a.batch;
  j["hidden"] = a.hidden;
  j["capacity"] = a.capacity;
  j["prioritized"] = a.prioritized;
  j["threads"] = a.threads;
  j["updates"] = n;
  j["seconds"] = dt;
  j["updates_per_s"] = double(n) / dt;
  j["ms_per_update"] = 1000.0 * dt / double(n);
  j["cpu_seconds"] = cpu;
  j["updates_per_cpu_s"] = double(n) / cpu;
  j["backend"] = learner::matrix_backend();
#if defined(__AVX512F__)
  j["compiled_for"] = "avx512";
#elif defined(__AVX2__)
  j["compiled_for"] = "avx2";
#else
  j["compiled_for"] = "portable";
#endif
  j["last_critic_loss"] = loss;
  std::cout << j.dump() << std::endl;
}

}  // namespace

void register_learner_commands(CLI::App& /*app*/, CLI::App& bench) {
  auto args = std::make_shared<LearnerBenchArgs>();
  CLI::App* b = bench.add_subcommand(
      "learner", "DDPG/TD3 updates per second on a full replay buffer (one JSON line)");
  b->add_option("--obs-dim", args->obs_dim, "observation size")->check(CLI::Range(1, 4096));
  b->add_option("--act-dim", args->act_dim, "action size")->check(CLI::Range(1, 256));
  b->add_option("--batch", args->batch, "minibatch size (spec §6: 128)")
      ->check(CLI::Range(1, 65536));
  b->add_option("--threads", args->threads, "threads per update")->check(CLI::Range(1, 64));
  b->add_option("--seconds", args->seconds, "measured duration")->check(CLI::Range(0.01, 3600.0));
  b->add_option("--capacity", args->capacity, "replay capacity (spec §6: 50 000)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 31));
  b->add_option("--algorithm", args->algorithm, "ddpg or td3")
      ->check(CLI::IsMember({"ddpg", "td3"}));
  b->add_flag("--prioritized", args->prioritized, "prioritised replay");
  b->add_option("--hidden", args->hidden, "hidden widths (spec §6: 400 300)")->expected(1, 16);
  b->add_option("--seed", args->seed, "seed");
  b->callback([args] {
    if (args->batch < args->threads) {
      throw std::invalid_argument("bench learner: --batch (" + std::to_string(args->batch) +
                                  ") must be >= --threads (" + std::to_string(args->threads) + ")");
    }
    run_learner_bench(*args);
  });
}

}  // namespace freefloat::app
