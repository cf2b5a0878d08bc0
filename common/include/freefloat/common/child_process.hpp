// A child process whose stdout and stderr go to a log file, owned like any
// other resource: it is SIGKILLed and reaped if still running when the object
// is destroyed, so an exception or a failed assertion never leaves a learner,
// an actor or a training run behind. Used by the local cluster, `reproduce`
// and the multi-process tests.
//
//   common::ChildProcess learner({binary, "learner", "--run-dir", dir},
//                                common::log_to("learner.log"));
//   if (auto status = learner.wait_for(std::chrono::seconds(5))) { /* exited */ }
//   learner.stop(std::chrono::seconds(10));  // SIGTERM, then SIGKILL after 10 s
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace freefloat::common {

struct ChildProcessOptions {
  std::string log_path;      // stdout and stderr; empty: inherit the parent's
  bool append_log = true;    // false: truncate the log first
  bool search_path = false;  // argv[0] without a '/' is looked up in PATH
  // Set (or replaced) in the child's environment, the rest inherited.
  std::vector<std::pair<std::string, std::string>> environment;
};

// Options with stdout and stderr to `path` (appended to, or truncated first).
inline ChildProcessOptions log_to(std::string path, bool append = true) {
  ChildProcessOptions o;
  o.log_path = std::move(path);
  o.append_log = append;
  return o;
}

class ChildProcess {
 public:
  ChildProcess() = default;  // no process
  // Starts argv (argv[0] the program). Throws std::invalid_argument for an
  // empty argv and std::runtime_error naming the program when it cannot start.
  ChildProcess(std::vector<std::string> argv, ChildProcessOptions options = {});
  ~ChildProcess();
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Whether it is still running (reaps it if it has exited).
  bool running();
  // Its exit status once it has exited (the exit code, 128 + the signal when
  // a signal ended it), without waiting.
  std::optional<int> exit_status();
  // Waits up to `timeout` for it to exit.
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  // Waits until it exits.
  int wait();
  // Sends `sig` if it is still running.
  void signal(int sig) const;
  // SIGTERM, up to `grace` to exit, then SIGKILL; returns the exit status.
  int stop(std::chrono::milliseconds grace);

  pid_t pid() const { return pid_; }
  const std::string& program() const { return program_; }
  const std::string& log_path() const { return log_path_; }
  // Everything written to the log so far ("" when there is none).
  std::string log() const;

 private:
  void finish(int wait_status);
  void kill_and_reap() noexcept;

  pid_t pid_ = -1;  // > 0 while running and not yet reaped
  std::optional<int> status_;
  std::string program_;
  std::string log_path_;
};

// "exit code 3", "killed by signal 9 (Killed)" for an exit status as returned
// above.
std::string describe_exit_status(int status);

}  // namespace freefloat::common
