// A child `freefloat` process for the multi-process tests (tests/services,
// tests/bridge): common::ChildProcess running FREEFLOAT_BINARY, its stdout
// and stderr in a log file; SIGKILLed and reaped if still running when the
// object goes out of scope, so a failed assertion never leaves a learner or
// an actor behind.
#pragma once

#include "freefloat/common/child_process.hpp"

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace freefloat::testing_support {

class ChildProcess {
 public:
  enum class Log { kAppend, kTruncate };

  // Runs FREEFLOAT_BINARY with `args`.
  ChildProcess(std::vector<std::string> args, std::string log, Log mode = Log::kAppend)
      : process_(with_binary(std::move(args)),
                 common::log_to(std::move(log), mode == Log::kAppend)) {}

  void kill(int sig) const { process_.signal(sig); }
  // Exit status (128 + signal when killed) after waiting up to `timeout`;
  // -1 if it is still running then.
  int wait(std::chrono::milliseconds timeout) { return process_.wait_for(timeout).value_or(-1); }
  // Everything the process has written so far.
  std::string log() const { return process_.log(); }

 private:
  static std::vector<std::string> with_binary(std::vector<std::string> args) {
    args.insert(args.begin(), FREEFLOAT_BINARY);
    return args;
  }
  common::ChildProcess process_;
};

}  // namespace freefloat::testing_support
