#include "freefloat/common/child_process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace freefloat::common {

namespace {

// The parent's environment with `extra` set on top.
std::vector<std::string> child_environment(
    const std::vector<std::pair<std::string, std::string>>& extra) {
  std::set<std::string> replaced;
  for (const auto& kv : extra) replaced.insert(kv.first);
  std::vector<std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string entry = *e;
    if (replaced.count(entry.substr(0, entry.find('='))) == 0) env.push_back(entry);
  }
  for (const auto& [key, value] : extra) env.push_back(key + "=" + value);
  return env;
}

std::vector<char*> pointers(std::vector<std::string>& strings) {
  std::vector<char*> p;
  p.reserve(strings.size() + 1);
  for (auto& s : strings) p.push_back(s.data());
  p.push_back(nullptr);
  return p;
}

// Owns a posix_spawn_file_actions_t for the duration of one spawn.
class FileActions {
 public:
  FileActions() { posix_spawn_file_actions_init(&actions_); }
  ~FileActions() { posix_spawn_file_actions_destroy(&actions_); }
  FileActions(const FileActions&) = delete;
  FileActions& operator=(const FileActions&) = delete;
  posix_spawn_file_actions_t* get() { return &actions_; }

 private:
  posix_spawn_file_actions_t actions_;
};

}  // namespace

ChildProcess::ChildProcess(std::vector<std::string> argv, ChildProcessOptions options)
    : program_(argv.empty() ? std::string() : argv.front()), log_path_(options.log_path) {
  if (argv.empty()) throw std::invalid_argument("ChildProcess: no program to run");
  FileActions actions;
  if (!log_path_.empty()) {
    const int flags = O_WRONLY | O_CREAT | (options.append_log ? O_APPEND : O_TRUNC);
    posix_spawn_file_actions_addopen(actions.get(), STDOUT_FILENO, log_path_.c_str(), flags, 0644);
    posix_spawn_file_actions_adddup2(actions.get(), STDOUT_FILENO, STDERR_FILENO);
  }
  std::vector<std::string> env = child_environment(options.environment);
  std::vector<char*> args = pointers(argv);
  std::vector<char*> envp = pointers(env);
  const int rc =
      options.search_path
          ? posix_spawnp(&pid_, program_.c_str(), actions.get(), nullptr, args.data(), envp.data())
          : posix_spawn(&pid_, program_.c_str(), actions.get(), nullptr, args.data(), envp.data());
  if (rc != 0) {
    pid_ = -1;
    throw std::runtime_error("cannot start '" + program_ + "': " + std::strerror(rc) +
                             (log_path_.empty() ? "" : " (log " + log_path_ + ")"));
  }
}

ChildProcess::~ChildProcess() { kill_and_reap(); }

ChildProcess::ChildProcess(ChildProcess&& other) noexcept
    : pid_(std::exchange(other.pid_, -1)),
      status_(std::exchange(other.status_, std::nullopt)),
      program_(std::move(other.program_)),
      log_path_(std::move(other.log_path_)) {}

ChildProcess& ChildProcess::operator=(ChildProcess&& other) noexcept {
  if (this != &other) {
    kill_and_reap();
    pid_ = std::exchange(other.pid_, -1);
    status_ = std::exchange(other.status_, std::nullopt);
    program_ = std::move(other.program_);
    log_path_ = std::move(other.log_path_);
  }
  return *this;
}

void ChildProcess::finish(int wait_status) {
  pid_ = -1;
  if (WIFEXITED(wait_status)) {
    status_ = WEXITSTATUS(wait_status);
  } else if (WIFSIGNALED(wait_status)) {
    status_ = 128 + WTERMSIG(wait_status);
  } else {
    status_ = -1;
  }
}

void ChildProcess::kill_and_reap() noexcept {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGKILL);
  int wait_status = 0;
  while (::waitpid(pid_, &wait_status, 0) < 0 && errno == EINTR) {
  }
  finish(wait_status);
}

bool ChildProcess::running() {
  if (pid_ <= 0) return false;
  int wait_status = 0;
  const pid_t r = ::waitpid(pid_, &wait_status, WNOHANG);
  if (r == pid_) {
    finish(wait_status);
  } else if (r < 0 && errno == ECHILD) {
    pid_ = -1;  // reaped elsewhere: it is gone, its status unknown
    status_ = -1;
  }
  return pid_ > 0;
}

std::optional<int> ChildProcess::exit_status() {
  running();
  return status_;
}

std::optional<int> ChildProcess::wait_for(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (running() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return status_;
}

int ChildProcess::wait() {
  if (pid_ > 0) {
    int wait_status = 0;
    pid_t r;
    while ((r = ::waitpid(pid_, &wait_status, 0)) < 0 && errno == EINTR) {
    }
    if (r == pid_) {
      finish(wait_status);
    } else {
      pid_ = -1;
      status_ = -1;
    }
  }
  return status_.value_or(-1);
}

void ChildProcess::signal(int sig) const {
  if (pid_ > 0) ::kill(pid_, sig);
}

int ChildProcess::stop(std::chrono::milliseconds grace) {
  if (!running()) return status_.value_or(-1);
  signal(SIGTERM);
  if (!wait_for(grace)) kill_and_reap();
  return status_.value_or(-1);
}

std::string ChildProcess::log() const {
  if (log_path_.empty()) return {};
  std::ifstream in(log_path_);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string describe_exit_status(int status) {
  if (status > 128 && status < 128 + 65) {
    const int sig = status - 128;
    const char* name = ::strsignal(sig);
    return "killed by signal " + std::to_string(sig) + (name ? std::string(" (") + name + ")" : "");
  }
  if (status < 0) return "unknown exit status";
  return "exit code " + std::to_string(status);
}

}  // namespace freefloat::common
