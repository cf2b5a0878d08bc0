// `freefloat keygen` (CURVE key pairs for the cluster, docs/protocol.md
// "Security") and `freefloat bench ingest` (transitions per second the
// learner's ingest edge accepts from K pushers on loopback tcp,
// docs/performance.md "Transport").
#include "commands.hpp"

#include "freefloat/common/random.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/curve.hpp"
#include "freefloat/transport/endpoints.hpp"
#include "freefloat/transport/fleet_keys.hpp"

#include <nlohmann/json.hpp>

#include <time.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace freefloat::app {
namespace {

double cpu_seconds(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct KeygenOptions {
  std::string out;
  std::string name = "freefloat";
  std::string fleet;  // a whole fleet's keys instead of one pair
  int actors = 16;
  bool force = false;
};

void run_fleet_keygen(const KeygenOptions& o) {
  const transport::FleetKeys keys = transport::write_fleet_keys(o.fleet, o.actors, o.force);
  const auto names = [](const std::vector<std::string>& roles) {
    std::string list;
    for (const std::string& r : roles) list += (list.empty() ? "" : ", ") + r;
    return list.empty() ? std::string("none") : list;
  };
  std::cout << "fleet keys in " << o.fleet << ": made " << keys.made.size() << " pair(s) ("
            << names(keys.made) << "), kept " << keys.kept.size() << "\n"
            << "learner allow-list: " << keys.authorized << " (" << keys.learner_clients
            << " keys: learner, evaluator, bridge, actor-1..actor-" << o.actors << ")\n"
            << "bridge allow-list:  " << keys.bridge_clients << " (operator)\n"
            << "secret files are mode 0600: keep them private\n";
}

void run_keygen(const KeygenOptions& o) {
  if (!o.fleet.empty()) {
    if (!o.out.empty())
      throw std::invalid_argument("keygen: give --out DIR or --fleet DIR, not both");
    run_fleet_keygen(o);
    return;
  }
  if (o.out.empty()) {
    throw std::invalid_argument(
        "keygen: give --out DIR (one key pair) or --fleet DIR (every key of a fleet)");
  }
  const transport::KeyPair keys = transport::generate_keypair();
  transport::write_keypair(keys, o.out, o.name, o.force);
  std::cout << "wrote " << o.out << "/" << o.name << ".secret (mode 0600, keep it private)\n"
            << "wrote " << o.out << "/" << o.name << ".public\n"
            << "public key: " << keys.public_key << "\n";
}

struct IngestOptions {
  int pushers = 2;
  double seconds = 3.0;
  int batch = 256;
  int obs_dim = 43;
  int act_dim = 6;
  double warmup_seconds = 0.5;
};

// Frames a pusher cycles through: distinct valid batches, encoded up front so
// the benchmark measures the learner's side (receive + checksum + parse +
// validate), not the actors' encoding.
std::vector<std::string> make_frames(const IngestOptions& o, const transport::Expectations& e,
                                     std::uint32_t actor_id) {
  common::Rng rng(common::derive_seed(20240607, actor_id));
  transport::TransitionBatchBuilder b(transport::make_header(e.run_id, e.config_hash), actor_id,
                                      e.obs_dim, e.act_dim, static_cast<std::size_t>(o.batch));
  std::vector<float> obs(e.obs_dim), next(e.obs_dim), act(e.act_dim);
  std::vector<std::string> frames(8);
  for (std::string& f : frames) {
    for (int i = 0; i < o.batch; ++i) {
      for (float& v : obs) v = static_cast<float>(rng.normal());
      for (float& v : next) v = static_cast<float>(rng.normal());
      for (float& v : act) v = static_cast<float>(rng.uniform(-1.0, 1.0));
      b.add(obs, act, static_cast<float>(rng.normal()), next, rng.uniform() < 0.001,
            i + 1 == o.batch, 0.99f);
    }
    b.finish(f);
  }
  return frames;
}

// The frames' expectations, after checking the options a user typed.
transport::Expectations bench_expectations(const IngestOptions& o) {
  if (o.pushers < 1 || o.pushers > 64) throw std::invalid_argument("--pushers must be 1..64");
  if (o.batch < 1 || o.batch > 65536) throw std::invalid_argument("--batch must be 1..65536");
  if (!(o.seconds > 0)) throw std::invalid_argument("--seconds must be > 0");
  if (o.obs_dim < 1 || o.act_dim < 1)
    throw std::invalid_argument("--obs-dim/--act-dim must be >= 1");
  transport::Expectations e;
  e.run_id = "bench-ingest";
  e.config_hash = 0x5eed;
  e.obs_dim = static_cast<std::uint32_t>(o.obs_dim);
  e.act_dim = static_cast<std::uint32_t>(o.act_dim);
  e.max_transitions = static_cast<std::uint32_t>(o.batch);

  return e;
}

// Decode-only throughput (one thread, no sockets): the ceiling of the edge.
void bench_decode_only(const IngestOptions& o, const transport::Expectations& e) {
  const std::vector<std::string> frames = make_frames(o, e, 999);
  transport::TransitionDecoder decoder(e);
  std::uint64_t n = 0, bytes = 0;
  const auto t0 = std::chrono::steady_clock::now();
  double elapsed = 0;
  while (elapsed < std::min(1.0, o.seconds)) {
    for (const std::string& f : frames) {
      if (!decoder.decode(f)) throw std::runtime_error("bench frame rejected");
      n += decoder.size();
      bytes += f.size();
    }
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  nlohmann::json j{{"bench", "ingest_decode"},
                   {"batch", o.batch},
                   {"obs_dim", o.obs_dim},
                   {"act_dim", o.act_dim},
                   {"frame_bytes", frames[0].size()},
                   {"seconds", elapsed},
                   {"transitions_per_s", static_cast<double>(n) / elapsed},
                   {"mbytes_per_s", static_cast<double>(bytes) / elapsed / 1e6}};
  std::cout << j.dump() << std::endl;
}

// What the receiver of the loopback run counted while measuring.
struct IngestTally {
  std::uint64_t transitions = 0, batches = 0, bytes = 0, rejected = 0, would_block = 0;
  double seconds = 0, process_cpu = 0, receiver_cpu = 0;
};

void print_ingest(const IngestOptions& o, const IngestTally& t) {
  const double elapsed = t.seconds;
  const std::uint64_t transitions = t.transitions;
  const double receiver_cpu = t.receiver_cpu;
  nlohmann::json j{{"bench", "ingest"},
                   {"pushers", o.pushers},
                   {"batch", o.batch},
                   {"obs_dim", o.obs_dim},
                   {"act_dim", o.act_dim},
                   {"transport", "tcp loopback"},
                   {"seconds", elapsed},
                   {"batches", t.batches},
                   {"transitions", transitions},
                   {"transitions_per_s", static_cast<double>(transitions) / elapsed},
                   {"mbytes_per_s", static_cast<double>(t.bytes) / elapsed / 1e6},
                   {"rejected", t.rejected},
                   {"process_cpu_seconds", t.process_cpu},
                   {"receiver_cpu_seconds", receiver_cpu},
                   {"transitions_per_receiver_cpu_s",
                    receiver_cpu > 0 ? static_cast<double>(transitions) / receiver_cpu : 0.0},
                   {"pusher_would_block", t.would_block},
                   {"hardware_threads", std::thread::hardware_concurrency()}};
  std::cout << j.dump() << std::endl;
}

// K pusher threads on one context, the receiver on another (actors and the
// learner are separate processes), over loopback tcp.
IngestTally bench_loopback(const IngestOptions& o, const transport::Expectations& e) {
  transport::Context learner_ctx(1);
  transport::Context actors_ctx(1);
  transport::PullReceiver ingest(learner_ctx, "tcp://127.0.0.1:*");
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> would_block{0};
  std::vector<std::thread> pushers;
  for (int k = 0; k < o.pushers; ++k) {
    pushers.emplace_back([&, k] {
      transport::PushSender push(actors_ctx, ingest.endpoint());
      const std::vector<std::string> frames = make_frames(o, e, static_cast<std::uint32_t>(k));
      for (std::size_t i = 0; !stop.load(std::memory_order_relaxed); ++i) {
        if (push.send(frames[i % frames.size()], std::chrono::milliseconds(50)) ==
            transport::SendResult::kWouldBlock) {
          ++would_block;
        }
      }
    });
  }
  transport::TransitionDecoder decoder(e);
  transport::RejectCounter rejects;
  std::uint64_t transitions = 0, batches = 0, bytes = 0;
  const auto start = std::chrono::steady_clock::now();
  auto measured_from = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(o.warmup_seconds));
  const auto end = measured_from + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>(o.seconds));
  bool measuring = false;
  // CPU time as well as wall time: on a shared machine the wall-clock rate
  // says more about the neighbours than about the code.
  double process_cpu0 = 0, receiver_cpu0 = 0;
  for (auto now = start; now < end; now = std::chrono::steady_clock::now()) {
    if (!measuring && now >= measured_from) {
      measuring = true;
      measured_from = now;
      transitions = batches = bytes = 0;
      process_cpu0 = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
      receiver_cpu0 = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
    }
    const auto frame = ingest.receive(std::chrono::milliseconds(100));
    if (!frame) continue;
    const transport::Status s = decoder.decode(*frame);
    if (!s) {
      if (rejects.record(s.reason())) std::cerr << "bench ingest: rejected: " << s.detail() << "\n";
      continue;
    }
    transitions += decoder.size();
    ++batches;
    bytes += frame->size();
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - measured_from).count();
  const double process_cpu = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - process_cpu0;
  const double receiver_cpu = cpu_seconds(CLOCK_THREAD_CPUTIME_ID) - receiver_cpu0;
  stop = true;
  for (auto& t : pushers) t.join();
  return IngestTally{.transitions = transitions,
                     .batches = batches,
                     .bytes = bytes,
                     .rejected = rejects.total(),
                     .would_block = would_block.load(),
                     .seconds = elapsed,
                     .process_cpu = process_cpu,
                     .receiver_cpu = receiver_cpu};
}

void run_bench_ingest(const IngestOptions& o) {
  const transport::Expectations e = bench_expectations(o);
  bench_decode_only(o, e);
  print_ingest(o, bench_loopback(o, e));
}

}  // namespace

void register_transport_commands(CLI::App& app, CLI::App& bench) {
  auto keygen = std::make_shared<KeygenOptions>();
  CLI::App* kg = app.add_subcommand(
      "keygen",
      "Write a CURVE key pair (DIR/NAME.public, DIR/NAME.secret) for cluster sockets, or with "
      "--fleet every key of a fleet and its allow-lists");
  kg->add_option("--out", keygen->out, "Directory for the key files (created if missing)");
  kg->add_option("--name", keygen->name, "File name stem")->capture_default_str();
  kg->add_option("--fleet", keygen->fleet,
                 "Directory for a fleet's keys (docs/deployment.md \"CURVE keys\"): one pair per "
                 "role (learner, evaluator, bridge, operator, actor-1..N) and the allow-lists "
                 "authorized and bridge-clients; existing pairs are kept");
  kg->add_option("--actors", keygen->actors, "With --fleet: actor key pairs to hold")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  kg->add_flag("--force", keygen->force,
               "Replace an existing key pair of that name (with --fleet: remake every pair)");
  kg->callback([keygen] { run_keygen(*keygen); });

  auto ingest = std::make_shared<IngestOptions>();
  CLI::App* bi = bench.add_subcommand(
      "ingest", "Transitions/s the learner's ingest accepts from K pushers on loopback tcp");
  bi->add_option("--pushers", ingest->pushers, "Pusher threads (actors)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  bi->add_option("--seconds", ingest->seconds, "Measured duration")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  bi->add_option("--batch", ingest->batch, "Transitions per batch")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
  bi->add_option("--obs-dim", ingest->obs_dim, "Observation size")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  bi->add_option("--act-dim", ingest->act_dim, "Action size")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  bi->add_option("--warmup", ingest->warmup_seconds, "Unmeasured warm-up seconds")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  bi->callback([ingest] { run_bench_ingest(*ingest); });
}

}  // namespace freefloat::app
