// A peer that floods the learner's ingest through blocking sends and leaves
// with frames still queued, round after round: random bytes, empty frames,
// multipart messages and frames of 1-8 MB. Leaving while the learner's pipe
// from it sits at its high-water mark is the pattern that once aborted
// libzmq 4.3.4 inside the learner (docs/operations.md, "Known limitations");
// the learner must stay up, keep learning from a real actor beside it, and
// stop cleanly. FREEFLOAT_HOSTILE_ROUNDS raises the number of rounds for a
// longer stress run.
#include "cluster_support.hpp"

#include <zmq.hpp>

namespace {

int hostile_rounds() {
  const char* text = std::getenv("FREEFLOAT_HOSTILE_ROUNDS");
  if (text == nullptr || *text == '\0') return 4;
  return std::max(1, std::atoi(text));
}

// One round: a fresh PUSH socket, blocking sends until one has waited 200 ms
// (the pipe to the learner is full) or `frames` went out, then closed at
// once with whatever is still queued.
std::int64_t hostile_round(zmq::context_t& ctx, const std::string& ingest, std::mt19937& gen,
                           const std::string& big, const std::string& other_run, int frames) {
  zmq::socket_t push(ctx, zmq::socket_type::push);
  push.set(zmq::sockopt::sndtimeo, 200);
  push.set(zmq::sockopt::linger, 0);
  push.connect(ingest);
  std::int64_t sent = 0;
  bool full = false;
  std::string frame;
  const auto send = [&](std::string_view bytes, zmq::send_flags flags) {
    if (full) return;
    if (push.send(zmq::buffer(bytes), flags))
      ++sent;
    else
      full = true;
  };
  for (int i = 0; i < frames && !full; ++i) {
    switch (i % 8) {
      case 0:
      case 1:
      case 2:  // random bytes
        frame.assign(1 + gen() % 4096, '\0');
        for (auto& c : frame) c = static_cast<char>(gen());
        send(frame, zmq::send_flags::none);
        break;
      case 3:  // empty
        send({}, zmq::send_flags::none);
        break;
      case 4:  // multipart: an intact frame of another run, then junk parts
        send(other_run, zmq::send_flags::sndmore);
        send(std::string_view(big).substr(0, 1 + gen() % 512), zmq::send_flags::sndmore);
        send({}, zmq::send_flags::none);
        break;
      case 5:  // 1-8 MB, one in five of these slots
        if (i % 40 == 5) {
          const std::size_t size = (std::size_t{1} << 20) + gen() % (big.size() - (1u << 20));
          send(std::string_view(big).substr(gen() % (big.size() - size + 1), size),
               zmq::send_flags::none);
          break;
        }
        [[fallthrough]];
      default:  // intact frames of another run
        send(other_run, zmq::send_flags::none);
        break;
    }
  }
  return sent;  // the socket closes here with linger 0: queued frames are dropped
}

}  // namespace

TEST(LearnerService, PeersLeavingWithTheirPipeFullRoundAfterRoundNeverStopTheLearner) {
  TempDir dir("hostile-peers");
  // Networks whose updates take milliseconds and four updates per env step:
  // the rate limiter holds ingest back most of the time, so the hostile pipe
  // sits at its high-water mark when the peer leaves, as in a real run.
  std::string config = kTinyConfig;
  for (const auto& [from, to] : {std::pair<std::string, std::string>{"updates_per_env_step: 0.25",
                                                                     "updates_per_env_step: 4"},
                                 {"hidden: [16, 16]", "hidden: [256, 256]"},
                                 {"batch_size: 32", "batch_size: 256"}}) {
    ASSERT_NE(config.find(from), std::string::npos) << from;
    config.replace(config.find(from), from.size(), to);
  }
  const fs::path config_path = dir.path() / "rate-limited.yaml";
  std::ofstream(config_path) << config;
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config_path, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process actor(actor_args(ep, 0), dir.path() / "a0.log");
  auto s = wait_status(
      ep.addresses.requests, [](const auto& st) { return st.transitions_received() > 0; }, 60s);
  ASSERT_GT(s.transitions_received(), 0u) << read_text(dir.path() / "learner.log");

  const std::string other_run = another_runs_batch();
  std::mt19937 gen(11);
  std::string big(std::size_t{8} << 20, '\0');
  for (auto& c : big) c = static_cast<char>(gen());

  zmq::context_t ctx;
  std::int64_t sent = 0;
  const int rounds = hostile_rounds();
  for (int round = 0; round < rounds; ++round) {
    sent += hostile_round(ctx, ep.addresses.ingest, gen, big, other_run, 3000);
    // Alive after each disconnect: it answers, and the actor's data still arrives.
    const auto before = s.transitions_received();
    try {
      s = wait_status(
          ep.addresses.requests, [&](const auto& st) { return st.transitions_received() > before; },
          60s);
    } catch (const std::exception& e) {
      FAIL() << "round " << round << ": " << e.what() << "\n"
             << read_text(dir.path() / "learner.log");
    }
    ASSERT_GT(s.transitions_received(), before)
        << "round " << round << ": the learner stopped taking the actor's data\n"
        << read_text(dir.path() / "learner.log");
  }
  EXPECT_GT(sent, 8 * rounds) << "the hostile pipes never filled";
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0) << read_text(dir.path() / "learner.log");
  const std::string log = read_text(dir.path() / "learner.log");
  EXPECT_EQ(log.find("Assertion failed"), std::string::npos) << log;
  // Every hostile connection was counted (the actor's is the other one). A
  // close is only seen once libzmq reads past the frames the learner left in
  // that pipe, so by the end at least one, not necessarily all.
  const auto m = nlohmann::json::parse(metrics_value_line(run));
  EXPECT_GE(m.value("freefloat_learner_ingest_connections_accepted_total", 0.0), rounds + 1.0);
  EXPECT_GE(m.value("freefloat_learner_ingest_connections_closed_total", 0.0), 1.0);
}
