// Optional CURVE encryption and authentication for the cluster's sockets
// (ZeroMQ's CurveZMQ, docs/protocol.md "Security").
//
// Keys are Z85 text (40 characters). `freefloat keygen --out DIR` writes
//   DIR/NAME.public   the public key, one line (share it)
//   DIR/NAME.secret   the secret key, one line, mode 0600 (keep it)
// The learner uses its key pair as a CURVE server and runs a ZapHandler that
// admits only the client public keys listed in an allow-list file (one key per
// line, '#' comments). Each actor uses its own key pair plus the learner's
// public key.
//
//   Context ctx;
//   ZapHandler zap(ctx, read_key_list("allowed_actors.txt"));   // before binding
//   SocketOptions o;  o.curve_server = CurveServerKeys{read_keypair("learner.secret")};
//   PullReceiver ingest(ctx, "tcp://127.0.0.1:5555", o);
//
// Without a ZAP handler libzmq admits every client that knows the server's
// public key, so create the handler first, on the same Context.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace freefloat::transport {

class Context;

struct KeyPair {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;  // Z85, 40 characters
};

// True when libzmq was built with CURVE (libsodium/tweetnacl).
bool curve_available();

// A fresh key pair (zmq_curve_keypair). Throws std::runtime_error if CURVE is unavailable.
KeyPair generate_keypair();

// Writes DIR/NAME.public (0644) and DIR/NAME.secret (0600, created that way so
// it is never readable by others, even briefly). Creates DIR if missing.
// Refuses to overwrite an existing secret file unless `overwrite`. Throws
// std::runtime_error naming the path.
void write_keypair(const KeyPair& keys, const std::string& dir, const std::string& name,
                   bool overwrite = false);

// Reads a secret key file and derives its public key. Refuses (std::runtime_error
// naming the path) a file that is missing, not one Z85 key, or readable by
// group or others (fix: chmod 600 FILE).
KeyPair read_keypair(const std::string& secret_path);
// Reads a public key file (one Z85 key).
std::string read_public_key(const std::string& path);
// Reads an allow-list: one Z85 public key per line; blank lines and lines
// starting with '#' are skipped. Errors name the file and line.
std::vector<std::string> read_key_list(const std::string& path);
// The admitted keys of a `--curve-authorized PATH` flag: an allow-list file
// (read_key_list) or a directory whose *.public files are the keys (sorted by
// name). A directory without one is an error naming it.
std::vector<std::string> read_authorized_keys(const std::string& path);
// True if `key` is 40 characters of the Z85 alphabet and decodes.
bool is_z85_key(const std::string& key);

// Server side of a socket (the binding side: learner).
struct CurveServerKeys {
  KeyPair keys;
};
// Client side (actors, evaluator, tools): own pair + the server's public key.
struct CurveClientKeys {
  KeyPair keys;
  std::string server_public_key;
};

// A client's keys from a pair of command-line files, both or neither:
// nullopt when both paths are empty, the keys (read_keypair of the client's
// .secret, read_public_key of the server's .public) when both are given, and
// std::invalid_argument naming the missing flag when only one is.
std::optional<CurveClientKeys> read_client_keys(
    const std::string& client_secret_path, const std::string& server_public_path,
    std::string_view client_flag = "--curve-client-key",
    std::string_view server_flag = "--curve-server-key");

// ZAP (RFC 27) handler: a thread serving inproc://zeromq.zap.01 on `context`.
// Admits CURVE clients whose public key is listed; denies every other
// request (unlisted keys, and other mechanisms on sockets that ask ZAP).
// One per Context (the endpoint can be bound once); throws std::runtime_error
// if another handler already serves the context. Destroy it before the Context.
class ZapHandler {
 public:
  ZapHandler(Context& context, const std::vector<std::string>& allowed_public_keys);
  ~ZapHandler();
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;

  std::uint64_t admitted() const { return admitted_.load(); }
  std::uint64_t denied() const { return denied_.load(); }

 private:
  void run();
  struct Socket;
  Socket* socket_;  // owned; used only by the thread after construction
  std::set<std::string> allowed_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> admitted_{0};
  std::atomic<std::uint64_t> denied_{0};
  std::thread thread_;
};

}  // namespace freefloat::transport
