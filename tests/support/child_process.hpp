// A child `freefloat` process for the multi-process tests (tests/services,
// tests/bridge): its stdout and stderr go to a log file, and it is SIGKILLed
// and reaped if still running when the object goes out of scope, so a failed
// assertion never leaves a learner or an actor behind.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

namespace freefloat::testing_support {

class ChildProcess {
 public:
  enum class Log { kAppend, kTruncate };

  // Runs FREEFLOAT_BINARY with `args`.
  ChildProcess(std::vector<std::string> args, std::string log, Log mode = Log::kAppend)
      : log_(std::move(log)) {
    args.insert(args.begin(), FREEFLOAT_BINARY);
    pid_ = ::fork();
    if (pid_ == 0) {
      const int flags = O_WRONLY | O_CREAT | (mode == Log::kAppend ? O_APPEND : O_TRUNC);
      const int fd = ::open(log_.c_str(), flags, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
  }
  ~ChildProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  void kill(int sig) const {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  // Exit status (128 + signal when killed) after waiting up to `timeout`;
  // -1 if it is still running then.
  int wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (pid_ > 0 && std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  // Everything the process has written so far.
  std::string log() const {
    std::ifstream in(log_);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }

 private:
  pid_t pid_ = -1;
  std::string log_;
};

}  // namespace freefloat::testing_support
