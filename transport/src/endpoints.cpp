#include "freefloat/transport/endpoints.hpp"

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace freefloat::transport {
namespace {

using common::Address;
using common::parse_address;
using common::parse_connect_address;
using common::require_local_unless_allowed;

int ms(std::chrono::milliseconds d) { return static_cast<int>(d.count()); }

void configure(zmq::socket_t& s, const SocketOptions& o, bool binding) {
  // linger 0: closing a socket (or recreating a stuck REQ) never waits for
  // undeliverable messages; shutdown is never held up by a dead peer.
  s.set(zmq::sockopt::linger, 0);
  s.set(zmq::sockopt::sndhwm, o.send_hwm);
  s.set(zmq::sockopt::rcvhwm, o.recv_hwm);
  s.set(zmq::sockopt::sndbuf, o.kernel_send_buffer);
  s.set(zmq::sockopt::rcvbuf, o.kernel_recv_buffer);
  s.set(zmq::sockopt::maxmsgsize, o.max_message_bytes);
  s.set(zmq::sockopt::reconnect_ivl, ms(o.reconnect_ivl));
  s.set(zmq::sockopt::reconnect_ivl_max, ms(o.reconnect_ivl_max));
  s.set(zmq::sockopt::tcp_keepalive, 1);
  s.set(zmq::sockopt::tcp_keepalive_idle, static_cast<int>(o.keepalive_idle.count()));
  s.set(zmq::sockopt::tcp_keepalive_intvl, static_cast<int>(o.keepalive_interval.count()));
  s.set(zmq::sockopt::tcp_keepalive_cnt, o.keepalive_probes);
  s.set(zmq::sockopt::tcp_maxrt, ms(o.max_retransmit));
  if (binding && o.curve_client) {
    throw std::invalid_argument(
        "SocketOptions: a binding socket is the CURVE server; set curve_server, not curve_client");
  }
  if (!binding && o.curve_server) {
    throw std::invalid_argument(
        "SocketOptions: a connecting socket is the CURVE client; set curve_client, not "
        "curve_server");
  }
  if (o.curve_server) {
    s.set(zmq::sockopt::curve_server, 1);
    s.set(zmq::sockopt::curve_secretkey, o.curve_server->keys.secret_key);
    // A ZAP domain makes libzmq consult the ZapHandler (if one runs on the context).
    s.set(zmq::sockopt::zap_domain, "freefloat");
  }
  if (o.curve_client) {
    s.set(zmq::sockopt::curve_serverkey, o.curve_client->server_public_key);
    s.set(zmq::sockopt::curve_publickey, o.curve_client->keys.public_key);
    s.set(zmq::sockopt::curve_secretkey, o.curve_client->keys.secret_key);
  }
}

std::string bind(zmq::socket_t& s, std::string_view text, const SocketOptions& o) {
  const Address a = parse_address(text);
  require_local_unless_allowed(a, o.allow_remote, "allow_remote (--allow-remote)");
  try {
    s.bind(a.to_string());
  } catch (const zmq::error_t& e) {
    throw std::runtime_error("cannot bind " + a.to_string() + ": " + e.what() +
                             (e.num() == EADDRINUSE ? " (another process holds the port?)" : ""));
  }
  return s.get(zmq::sockopt::last_endpoint);
}

void connect(zmq::socket_t& s, std::string_view text) {
  const Address a = parse_connect_address(text);
  try {
    s.connect(a.to_string());
  } catch (const zmq::error_t& e) {
    throw std::runtime_error("cannot connect to " + a.to_string() + ": " + e.what());
  }
}

// Polls one socket; EINTR (a signal, e.g. SIGTERM for shutdown) counts as
// "nothing ready" so the caller's loop can look at its stop flag.
bool wait_for(zmq::socket_t& s, short events, std::chrono::milliseconds timeout) {
  zmq::pollitem_t item{static_cast<void*>(s), 0, events, 0};
  try {
    return zmq::poll(&item, 1, timeout) > 0 && (item.revents & events) != 0;
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return false;
    throw;
  }
}

std::optional<std::string_view> receive_into(zmq::socket_t& s, zmq::message_t& m,
                                             std::chrono::milliseconds timeout) {
  if (!wait_for(s, ZMQ_POLLIN, timeout)) return std::nullopt;
  if (!s.recv(m, zmq::recv_flags::dontwait)) return std::nullopt;
  return std::string_view(static_cast<const char*>(m.data()), m.size());
}

}  // namespace

Context::Context(int io_threads) : context_(io_threads) {}

PushSender::PushSender(Context& context, std::string_view endpoint, const SocketOptions& options)
    : socket_(context.native(), zmq::socket_type::push) {
  configure(socket_, options, false);
  socket_.set(zmq::sockopt::immediate, 1);
  connect(socket_, endpoint);
}

SendResult PushSender::try_send(std::string_view frame) {
  return socket_.send(zmq::buffer(frame), zmq::send_flags::dontwait) ? SendResult::kSent
                                                                     : SendResult::kWouldBlock;
}

SendResult PushSender::send(std::string_view frame, std::chrono::milliseconds timeout) {
  if (try_send(frame) == SendResult::kSent) return SendResult::kSent;
  if (!wait_for(socket_, ZMQ_POLLOUT, timeout)) return SendResult::kWouldBlock;
  return try_send(frame);
}

PullReceiver::PullReceiver(Context& context, std::string_view endpoint,
                           const SocketOptions& options)
    : socket_(context.native(), zmq::socket_type::pull),
      monitor_(context.native(), zmq::socket_type::pair) {
  configure(socket_, options, true);
  // One inproc name per socket: the address of this object is unique while it lives.
  const std::string monitor_address =
      "inproc://freefloat-pull-monitor-" + std::to_string(reinterpret_cast<std::uintptr_t>(this));
  if (zmq_socket_monitor(socket_.handle(), monitor_address.c_str(),
                         ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED) != 0) {
    throw std::runtime_error("cannot monitor the ingest socket's connections: " +
                             std::string(zmq_strerror(zmq_errno())));
  }
  monitor_.set(zmq::sockopt::linger, 0);
  monitor_.connect(monitor_address);
  endpoint_ = bind(socket_, endpoint, options);
}

PullReceiver::~PullReceiver() { zmq_socket_monitor(socket_.handle(), nullptr, 0); }

ConnectionCounts PullReceiver::connections() {
  // Each event is two frames: 16-bit event id + 32-bit value, then the peer's address.
  zmq::message_t event, address;
  while (monitor_.recv(event, zmq::recv_flags::dontwait)) {
    if (event.more()) (void)monitor_.recv(address, zmq::recv_flags::dontwait);
    if (event.size() < sizeof(std::uint16_t)) continue;
    std::uint16_t id = 0;
    std::memcpy(&id, event.data(), sizeof id);
    if (id == ZMQ_EVENT_ACCEPTED) ++connections_.accepted;
    if (id == ZMQ_EVENT_DISCONNECTED) ++connections_.closed;
  }
  return connections_;
}

std::optional<std::string_view> PullReceiver::receive(std::chrono::milliseconds timeout) {
  // Fast path without a poll: under load a frame is almost always waiting.
  if (socket_.recv(message_, zmq::recv_flags::dontwait)) {
    return std::string_view(static_cast<const char*>(message_.data()), message_.size());
  }
  return receive_into(socket_, message_, timeout);
}

Publisher::Publisher(Context& context, std::string_view endpoint, const SocketOptions& options)
    : socket_(context.native(), zmq::socket_type::pub) {
  configure(socket_, options, true);
  endpoint_ = bind(socket_, endpoint, options);
}

void Publisher::publish(std::string_view frame) {
  (void)socket_.send(zmq::buffer(frame), zmq::send_flags::dontwait);
}

Subscriber::Subscriber(Context& context, std::string_view endpoint, bool newest_only,
                       const SocketOptions& options)
    : socket_(context.native(), zmq::socket_type::sub) {
  configure(socket_, options, false);
  if (newest_only) socket_.set(zmq::sockopt::conflate, 1);  // before connect
  socket_.set(zmq::sockopt::subscribe, "");
  connect(socket_, endpoint);
}

std::optional<std::string_view> Subscriber::receive(std::chrono::milliseconds timeout) {
  return receive_into(socket_, message_, timeout);
}

RequestClient::RequestClient(Context& context, std::string_view endpoint,
                             const RequestOptions& options)
    : context_(context), endpoint_(parse_connect_address(endpoint).to_string()), options_(options) {
  if (options_.attempts < 1 || options_.timeout.count() < 1) {
    throw std::invalid_argument("RequestOptions: attempts (" + std::to_string(options_.attempts) +
                                ") and timeout (" + std::to_string(options_.timeout.count()) +
                                " ms) must be >= 1");
  }
  open();
}

void RequestClient::open() {
  socket_.reset();
  socket_.emplace(context_.native(), zmq::socket_type::req);
  configure(*socket_, options_.socket, false);
  connect(*socket_, endpoint_);
}

std::optional<std::string_view> RequestClient::request(std::string_view frame) {
  for (int attempt = 0; attempt < options_.attempts; ++attempt) {
    // A fresh REQ socket queues the request until the server is reachable.
    if (socket_->send(zmq::buffer(frame), zmq::send_flags::dontwait)) {
      if (auto reply = receive_into(*socket_, message_, options_.timeout)) return reply;
    }
    ++retries_;
    open();  // the old socket waits for a reply forever: replace it
  }
  return std::nullopt;
}

ReplyServer::ReplyServer(Context& context, std::string_view endpoint, const SocketOptions& options)
    : socket_(context.native(), zmq::socket_type::rep) {
  configure(socket_, options, true);
  endpoint_ = bind(socket_, endpoint, options);
}

bool RequestOrigin::local() const {
  return peer_address.empty() || peer_address.rfind("127.", 0) == 0 || peer_address == "::1" ||
         peer_address == "::ffff:127.0.0.1";
}

bool ReplyServer::serve_once(const Handler& handler, std::chrono::milliseconds timeout) {
  return serve_once(OriginHandler([&](std::string_view request, const RequestOrigin&,
                                      std::string& reply) { handler(request, reply); }),
                    timeout);
}

bool ReplyServer::serve_once(const OriginHandler& handler, std::chrono::milliseconds timeout) {
  const std::optional<std::string_view> request = receive_into(socket_, message_, timeout);
  if (!request) return false;
  RequestOrigin origin;
  // Message properties; zmq_msg_gets returns null where the transport has none.
  if (const char* peer = zmq_msg_gets(message_.handle(), "Peer-Address"))
    origin.peer_address = peer;
  if (const char* user = zmq_msg_gets(message_.handle(), "User-Id")) origin.user_id = user;
  reply_.clear();
  try {
    handler(*request, origin, reply_);
  } catch (...) {
    (void)socket_.send(zmq::message_t(), zmq::send_flags::dontwait);
    throw;
  }
  (void)socket_.send(zmq::buffer(reply_), zmq::send_flags::dontwait);
  return true;
}

}  // namespace freefloat::transport
