// ZeroMQ endpoints for the cluster's socket patterns (docs/protocol.md,
// "Sockets"). Each class owns one socket (RAII) and is used from one thread.
//
//   Context ctx;                                             // one per process
//   PullReceiver ingest(ctx, "tcp://127.0.0.1:*");           // learner: bind
//   PushSender push(ctx, ingest.endpoint());                 // actor: connect
//   if (push.try_send(frame) == SendResult::kWouldBlock) queue_or_drop(frame);
//   if (auto f = ingest.receive(std::chrono::milliseconds(100))) decoder.decode(*f);
//
//   Publisher pub(ctx, "tcp://127.0.0.1:5556");     Subscriber sub(ctx, pub.endpoint());
//   RequestClient req(ctx, "tcp://127.0.0.1:5557"); ReplyServer rep(ctx, ...);
//
// Bind addresses must be local unless SocketOptions::allow_remote is set
// (services bind to loopback by default). Sockets that connect reconnect on
// their own with back-off (reconnect_ivl .. reconnect_ivl_max), so an actor
// survives a learner restart without code of its own.
#pragma once

#include "freefloat/common/address.hpp"
#include "freefloat/transport/curve.hpp"

#include <zmq.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace freefloat::transport {

// The process's ZeroMQ context (I/O threads). Create one per process and
// destroy it last: sockets, handlers and endpoints must be gone first.
class Context {
 public:
  explicit Context(int io_threads = 1);
  zmq::context_t& native() { return context_; }

 private:
  zmq::context_t context_;
};

struct SocketOptions {
  int send_hwm = 1000;  // messages queued per peer before "would block" / drop
  int recv_hwm = 1000;
  // Kernel socket buffers (SO_SNDBUF / SO_RCVBUF), bytes; -1 = the OS's own
  // (autotuned up to megabytes on Linux). HWMs count messages, not bytes:
  // a stream that must not run ahead (ingest) bounds these too.
  int kernel_send_buffer = -1;
  int kernel_recv_buffer = -1;
  // Receivers: a peer that sends a larger message is disconnected by libzmq
  // (bounds memory). -1: no limit.
  std::int64_t max_message_bytes = std::int64_t{64} << 20;
  std::chrono::milliseconds reconnect_ivl{100};
  std::chrono::milliseconds reconnect_ivl_max{5000};
  // A dead peer is noticed by TCP, not by ZMTP heartbeats: a killed process's
  // kernel resets the connection at once; a silent one (cable, powered-off
  // host) fails keepalive_probes probes sent keepalive_interval apart after
  // keepalive_idle without traffic, and unacknowledged data fails after
  // max_retransmit (TCP_USER_TIMEOUT). libzmq 4.3.4 aborts the process
  // (`!_io_error`, stream_engine_base.cpp) when a heartbeat is written on a
  // connection whose input it stopped at the receive HWM: a learner whose
  // ingest is full, the normal backpressure, would die of it.
  std::chrono::seconds keepalive_idle{2};
  std::chrono::seconds keepalive_interval{1};
  int keepalive_probes = 3;
  std::chrono::milliseconds max_retransmit{5000};
  bool allow_remote = false;                    // permit binding a non-loopback address
  std::optional<CurveServerKeys> curve_server;  // binding side with CURVE
  std::optional<CurveClientKeys> curve_client;  // connecting side with CURVE
};

enum class SendResult { kSent, kWouldBlock };

// Actor -> learner transitions. Connects. ZMQ_IMMEDIATE: while the learner is
// unreachable nothing is queued inside ZeroMQ and try_send says kWouldBlock,
// so the actor's own bounded queue is the only buffer (and it counts drops).
class PushSender {
 public:
  PushSender(Context& context, std::string_view endpoint, const SocketOptions& options = {});
  // Never blocks.
  SendResult try_send(std::string_view frame);
  // Waits up to `timeout` for room; kWouldBlock if there was none.
  SendResult send(std::string_view frame, std::chrono::milliseconds timeout);

 private:
  zmq::socket_t socket_;
};

// Connections a bound socket has taken and lost since it was made. libzmq
// closes a connection when its peer leaves and also, without telling the
// application why, when the peer sends a message above max_message_bytes:
// counting the closes is how an operator sees either.
struct ConnectionCounts {
  std::uint64_t accepted = 0;
  std::uint64_t closed = 0;
};

// Learner ingest. Binds. Frames from all pushers are fair-queued.
class PullReceiver {
 public:
  PullReceiver(Context& context, std::string_view endpoint, const SocketOptions& options = {});
  ~PullReceiver();
  PullReceiver(const PullReceiver&) = delete;
  PullReceiver& operator=(const PullReceiver&) = delete;
  // The bound endpoint with the real port (for "tcp://127.0.0.1:*").
  const std::string& endpoint() const { return endpoint_; }
  // Waits up to `timeout` (0: poll). The view stays valid until the next call.
  std::optional<std::string_view> receive(std::chrono::milliseconds timeout);
  // Totals so far (reads the socket's pending connection events; never blocks).
  ConnectionCounts connections();

 private:
  zmq::socket_t socket_;
  zmq::socket_t monitor_;  // PAIR end of the socket's event monitor
  zmq::message_t message_;
  std::string endpoint_;
  ConnectionCounts connections_;
};

// Learner weight broadcast. Binds. publish() never blocks: a subscriber that
// is behind by send_hwm frames misses frames, which is harmless because each
// frame holds complete weights and only the newest matters.
class Publisher {
 public:
  Publisher(Context& context, std::string_view endpoint, const SocketOptions& options = {});
  const std::string& endpoint() const { return endpoint_; }
  void publish(std::string_view frame);

 private:
  zmq::socket_t socket_;
  std::string endpoint_;
};

// Actor / evaluator side of the broadcast. Connects, subscribes to everything.
// With `newest_only` (ZMQ_CONFLATE) the socket keeps only the latest frame,
// so a slow reader always gets the newest weights and memory stays bounded.
// A subscriber that has just connected misses earlier frames (slow joiner):
// get the current weights by request at join, then follow the broadcast.
class Subscriber {
 public:
  Subscriber(Context& context, std::string_view endpoint, bool newest_only = true,
             const SocketOptions& options = {});
  std::optional<std::string_view> receive(std::chrono::milliseconds timeout);

 private:
  zmq::socket_t socket_;
  zmq::message_t message_;
};

struct RequestOptions {
  std::chrono::milliseconds timeout{1000};  // per attempt
  int attempts = 3;                         // >= 1
  SocketOptions socket;
};

// Client of the request channel, with the lazy-pirate pattern: a REQ socket
// that timed out is stuck (it must receive before it may send), so after a
// timeout the socket is closed and recreated, and the request is sent again,
// up to `attempts` times. A late reply to an abandoned attempt is discarded
// with its socket. Requests must therefore be idempotent (they are: join,
// status and snapshot fetch only read).
class RequestClient {
 public:
  RequestClient(Context& context, std::string_view endpoint, const RequestOptions& options = {});
  // The reply, or nullopt after `attempts` timeouts. The view stays valid
  // until the next call.
  std::optional<std::string_view> request(std::string_view frame);
  std::uint64_t retries() const { return retries_; }  // sockets recreated so far

 private:
  void open();
  Context& context_;
  std::string endpoint_;
  RequestOptions options_;
  std::optional<zmq::socket_t> socket_;
  zmq::message_t message_;
  std::uint64_t retries_ = 0;
};

// Where a request came from, as libzmq reports it: the peer's IP address
// over TCP ("" over ipc/inproc or when unknown) and the ZAP user id (the
// client's Z85 public key under CURVE, "" without).
struct RequestOrigin {
  std::string peer_address;
  std::string user_id;
  // Same machine: a loopback peer (127.0.0.0/8, ::1) or a local transport.
  bool local() const;
};

// Server of the request channel. Binds.
class ReplyServer {
 public:
  // Fills `reply` from `request`. Should not throw: answer errors with an
  // ErrorReply. If it throws anyway, an empty reply is sent (so the REP socket
  // stays usable) and the exception propagates out of serve_once.
  using Handler = std::function<void(std::string_view request, std::string& reply)>;

  ReplyServer(Context& context, std::string_view endpoint, const SocketOptions& options = {});
  const std::string& endpoint() const { return endpoint_; }
  // Waits up to `timeout` for one request and answers it; false if none came.
  bool serve_once(const Handler& handler, std::chrono::milliseconds timeout);
  // The same, telling the handler where the request came from.
  using OriginHandler = std::function<void(std::string_view request, const RequestOrigin& origin,
                                           std::string& reply)>;
  bool serve_once(const OriginHandler& handler, std::chrono::milliseconds timeout);

 private:
  zmq::socket_t socket_;
  zmq::message_t message_;
  std::string reply_;
  std::string endpoint_;
};

}  // namespace freefloat::transport
