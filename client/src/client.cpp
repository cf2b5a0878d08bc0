#include "freefloat/client/client.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace freefloat::client {

namespace {

proto::Reply ask(const std::string& endpoint, proto::Request& request,
                 std::chrono::milliseconds timeout, const transport::SocketOptions& socket) {
  transport::Context context;
  transport::RequestClient client(context, endpoint,
                                  {.timeout = timeout, .attempts = 3, .socket = socket});
  *request.mutable_header() = transport::make_header("", 0);
  const std::string frame = transport::encode(request);
  const auto answer = client.request(frame);
  if (!answer) {
    throw std::runtime_error(
        "no answer from a learner at " + endpoint + " (3 attempts of " +
        std::to_string(timeout.count()) + " ms); is it running, is this its requests address" +
        (socket.curve_client ? ", and is this key on its --curve-authorized list?"
                             : "? (a learner with CURVE answers only clients "
                               "with --curve-client-key and --curve-server-key)"));
  }
  proto::Reply reply;
  const transport::Status s = transport::decode_reply(*answer, transport::Expectations{}, reply);
  if (!s) throw std::runtime_error("invalid reply from " + endpoint + ": " + s.detail());
  if (reply.has_error())
    throw std::runtime_error("the learner at " + endpoint + " refused: " + reply.error().message());
  return reply;
}

}  // namespace

proto::StatusReply query_status(const std::string& endpoint, std::chrono::milliseconds timeout,
                                const transport::SocketOptions& socket) {
  proto::Request request;
  request.mutable_status();
  proto::Reply reply = ask(endpoint, request, timeout, socket);
  if (!reply.has_status()) throw std::runtime_error("learner answered status with another body");
  return reply.status();
}

std::string status_table(const proto::StatusReply& s) {
  std::ostringstream t;
  const auto row = [&](const char* k, auto v) {
    t << std::left << std::setw(26) << k << v << "\n";
  };
  t << std::left << std::setw(26) << "uptime (s)" << std::fixed << std::setprecision(1)
    << s.uptime_seconds() << "\n";
  row("env steps", s.env_steps());
  row("transitions received", s.transitions_received());
  row("frames rejected", s.transitions_rejected());
  row("updates", s.updates());
  row("episodes", s.episodes());
  row("episodes diverged", s.episodes_diverged());
  t << std::left << std::setw(26) << "replay" << s.replay_size() << " / " << s.replay_capacity()
    << "\n";
  row("weights version", s.weights_version());
  row("latest snapshot", s.latest_snapshot_version());
  t << std::left << std::setw(26) << "success (last 100 train)" << std::fixed
    << std::setprecision(1) << 100.0 * s.recent_success_rate() << " %\n";
  t << std::left << std::setw(26) << "learner busy (updates)" << std::fixed << std::setprecision(0)
    << 100.0 * s.update_busy_ratio() << " % of the last ~2 s\n";
  t << "\nactor  last seen (s)  transitions  batches lost\n";
  for (const auto& a : s.actors()) {
    t << std::right << std::setw(5) << a.actor_id() << "  " << std::setw(13) << std::setprecision(1)
      << a.last_seen_seconds_ago() << "  " << std::setw(11) << a.transitions() << "  "
      << std::setw(12) << a.batches_lost() << "\n";
  }
  if (s.actors_size() == 0) t << "(no actor has sent transitions yet)\n";
  return t.str();
}

std::uint64_t pull_snapshot(const std::string& endpoint, const std::string& out,
                            SnapshotChoice choice, const transport::SocketOptions& socket,
                            std::chrono::milliseconds timeout) {
  if (choice.best && choice.version != 0)
    throw std::invalid_argument("ask for a snapshot version or for the best, not both");
  proto::Request request;
  request.mutable_snapshot()->set_version(choice.version);
  request.mutable_snapshot()->set_best(choice.best);
  proto::Reply reply = ask(endpoint, request, timeout, socket);
  if (!reply.has_snapshot())
    throw std::runtime_error("learner answered the snapshot request with another body");
  if (choice.best && !reply.snapshot().best())
    throw std::runtime_error("the learner at " + endpoint +
                             " does not know the best snapshot (an older build sends its "
                             "latest instead); nothing written. Pull --version N of the best "
                             "evaluation in RUN_DIR/eval/ instead");
  const std::string& bytes = reply.snapshot().snapshot_file();
  // Verified as if read from disk before anything is written.
  policy::parse_snapshot(bytes, "snapshot from " + endpoint);
  common::write_file_atomically(out, bytes);
  return reply.snapshot().version();
}

}  // namespace freefloat::client
