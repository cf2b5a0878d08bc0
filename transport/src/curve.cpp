#include "freefloat/transport/curve.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <zmq_addon.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>

namespace freefloat::transport {
namespace {

std::string trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  return s.substr(b);
}

std::string read_one_key(const std::string& path, const char* what) {
  std::string text = trim(common::read_file(path));
  if (!is_z85_key(text)) {
    throw std::runtime_error(path + ": not a " + std::string(what) +
                             " key file (expected one Z85 key of 40 characters, as written by "
                             "`freefloat keygen`)");
  }
  return text;
}

}  // namespace

bool curve_available() { return zmq_has("curve") != 0; }

bool is_z85_key(const std::string& key) {
  if (key.size() != 40) return false;
  std::array<std::uint8_t, 32> raw{};
  return zmq_z85_decode(raw.data(), key.c_str()) != nullptr;
}

KeyPair generate_keypair() {
  if (!curve_available()) {
    throw std::runtime_error(
        "this libzmq was built without CURVE support (libsodium); install "
        "Debian's libzmq5, which has it");
  }
  std::array<char, 41> pub{}, sec{};
  if (zmq_curve_keypair(pub.data(), sec.data()) != 0) {
    throw std::runtime_error(std::string("zmq_curve_keypair failed: ") + zmq_strerror(errno));
  }
  return {std::string(pub.data(), 40), std::string(sec.data(), 40)};
}

void write_keypair(const KeyPair& keys, const std::string& dir, const std::string& name,
                   bool overwrite) {
  if (!is_z85_key(keys.public_key) || !is_z85_key(keys.secret_key)) {
    throw std::invalid_argument("write_keypair: keys are not Z85 CURVE keys");
  }
  if (name.empty() || name.find('/') != std::string::npos) {
    throw std::invalid_argument("key name '" + name + "' must be non-empty and contain no '/'");
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create key directory " + dir + ": " + ec.message());
  const std::string secret_path = dir + "/" + name + ".secret";
  if (overwrite) ::unlink(secret_path.c_str());
  // Created 0600 with O_EXCL: never readable by others, not even for a moment,
  // and an existing secret is never clobbered by accident.
  const int fd = ::open(secret_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    const int err = errno;
    throw std::runtime_error(
        "cannot create " + secret_path + ": " + std::strerror(err) +
        (err == EEXIST ? " (a key pair exists; remove it or use --force)" : ""));
  }
  const std::string line = keys.secret_key + "\n";
  const bool ok = ::fchmod(fd, 0600) == 0 &&
                  ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) &&
                  ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  if (!ok) throw std::runtime_error("cannot write " + secret_path + ": " + std::strerror(err));
  common::write_file_atomically(dir + "/" + name + ".public", keys.public_key + "\n");
}

KeyPair read_keypair(const std::string& secret_path) {
  struct stat st {};
  if (::stat(secret_path.c_str(), &st) != 0) {
    throw std::runtime_error("cannot read secret key " + secret_path + ": " + std::strerror(errno));
  }
  if ((st.st_mode & 077) != 0) {
    throw std::runtime_error("secret key " + secret_path +
                             " is readable by group or others; refusing to use it (fix: chmod "
                             "600 " +
                             secret_path + ", and consider the key compromised)");
  }
  KeyPair k;
  k.secret_key = read_one_key(secret_path, "secret");
  std::array<char, 41> pub{};
  if (zmq_curve_public(pub.data(), k.secret_key.c_str()) != 0) {
    throw std::runtime_error(secret_path + ": cannot derive the public key (CURVE unavailable?)");
  }
  k.public_key.assign(pub.data(), 40);
  return k;
}

std::string read_public_key(const std::string& path) { return read_one_key(path, "public"); }

std::optional<CurveClientKeys> read_client_keys(const std::string& client_secret_path,
                                                const std::string& server_public_path,
                                                std::string_view client_flag,
                                                std::string_view server_flag) {
  if (client_secret_path.empty() != server_public_path.empty()) {
    throw std::invalid_argument(
        "CURVE needs both " + std::string(client_flag) + " (this client's .secret) and " +
        std::string(server_flag) + " (the server's .public); got only " +
        std::string(client_secret_path.empty() ? server_flag : client_flag));
  }
  if (client_secret_path.empty()) return std::nullopt;
  return CurveClientKeys{read_keypair(client_secret_path), read_public_key(server_public_path)};
}

std::vector<std::string> read_authorized_keys(const std::string& path) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(path)) return read_key_list(path);
  std::vector<std::string> files, keys;
  for (const auto& e : fs::directory_iterator(path))
    if (e.path().extension() == ".public") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) keys.push_back(read_public_key(f));
  if (keys.empty())
    throw std::invalid_argument("--curve-authorized " + path +
                                ": the directory holds no *.public key file");
  return keys;
}

std::vector<std::string> read_key_list(const std::string& path) {
  const std::string text = common::read_file(path);
  std::vector<std::string> keys;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    ++line_no;
    const std::string line = trim(text.substr(pos, end - pos));
    pos = end + 1;
    if (line.empty() || line.front() == '#') continue;
    if (!is_z85_key(line)) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) +
                               ": not a Z85 public key (40 characters; the content of a "
                               "NAME.public file from `freefloat keygen`)");
    }
    keys.push_back(line);
  }
  return keys;
}

// ---- ZapHandler ------------------------------------------------------------

struct ZapHandler::Socket {
  zmq::socket_t socket;
};

ZapHandler::ZapHandler(Context& context, const std::vector<std::string>& allowed_public_keys)
    : allowed_(allowed_public_keys.begin(), allowed_public_keys.end()) {
  for (const std::string& k : allowed_) {
    if (!is_z85_key(k)) throw std::invalid_argument("ZapHandler: '" + k + "' is not a Z85 key");
  }
  auto s = std::make_unique<Socket>(Socket{zmq::socket_t(context.native(), zmq::socket_type::rep)});
  s->socket.set(zmq::sockopt::linger, 0);
  try {
    s->socket.bind("inproc://zeromq.zap.01");
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(std::string("cannot start the ZAP handler: ") + e.what() +
                             " (only one ZapHandler per Context)");
  }
  socket_ = s.release();
  // The socket migrates to the thread; thread creation is the full fence
  // ZeroMQ requires for that.
  thread_ = std::thread([this] { run(); });
}

ZapHandler::~ZapHandler() {
  stop_ = true;
  thread_.join();
  delete socket_;
}

void ZapHandler::run() {
  zmq::socket_t& s = socket_->socket;
  std::vector<zmq::message_t> parts;
  while (!stop_) {
    zmq::pollitem_t item{static_cast<void*>(s), 0, ZMQ_POLLIN, 0};
    try {
      // The timeout bounds how long the destructor waits for the thread.
      if (zmq::poll(&item, 1, std::chrono::milliseconds(50)) == 0) continue;
      parts.clear();
      if (!zmq::recv_multipart(s, std::back_inserter(parts), zmq::recv_flags::dontwait)) continue;
    } catch (const zmq::error_t&) {
      continue;  // EINTR; ETERM cannot happen while we hold the socket
    }
    // RFC 27: version, request id, domain, address, identity, mechanism, credentials...
    std::string status = "400";
    std::string text = "denied";
    std::string user;
    if (parts.size() >= 6 && parts[0].to_string_view() == "1.0") {
      const std::string_view mechanism = parts[5].to_string_view();
      if (mechanism == "CURVE" && parts.size() >= 7 && parts[6].size() == 32) {
        std::array<char, 41> z85{};
        zmq_z85_encode(z85.data(), static_cast<const std::uint8_t*>(parts[6].data()), 32);
        user.assign(z85.data(), 40);
        if (allowed_.count(user) != 0) {
          status = "200";
          text = "OK";
        } else {
          text = "client key not in the allow-list";
        }
      } else {
        text = "only CURVE clients are admitted";
      }
    }
    (status == "200" ? admitted_ : denied_)++;
    const std::string request_id = parts.size() >= 2 ? parts[1].to_string() : std::string();
    std::array<zmq::const_buffer, 6> reply{zmq::str_buffer("1.0"), zmq::buffer(request_id),
                                           zmq::buffer(status),    zmq::buffer(text),
                                           zmq::buffer(user),      zmq::str_buffer("")};
    try {
      zmq::send_multipart(s, reply, zmq::send_flags::dontwait);
    } catch (const zmq::error_t&) {
      // The peer went away; nothing to answer.
    }
  }
}

}  // namespace freefloat::transport
