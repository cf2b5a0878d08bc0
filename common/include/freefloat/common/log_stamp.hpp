// UTC timestamps at the start of every line a stream writes, for the logs
// of long-running services (learner, actor, evaluator, bridge serve):
//
//   common::StampedLines stamped(std::cerr);   // until it goes out of scope
//   std::cerr << "[learner] started\n";         // 2026-12-21T07:01:02.345Z [learner] started
//
// The stamp is taken when a line's first character is written. The stream's
// own buffer still does the writing; destruction flushes and puts it back.
#pragma once

#include <chrono>
#include <functional>
#include <ostream>
#include <streambuf>
#include <string>

namespace freefloat::common {

// "2026-12-21T07:01:02.345Z" (ISO 8601, UTC, milliseconds).
std::string iso8601_utc(std::chrono::system_clock::time_point t);

class StampingBuffer : public std::streambuf {
 public:
  using Clock = std::function<std::chrono::system_clock::time_point()>;
  explicit StampingBuffer(std::streambuf* target, Clock clock = {});

 protected:
  int_type overflow(int_type c) override;
  std::streamsize xsputn(const char* s, std::streamsize n) override;
  int sync() override;

 private:
  bool stamp();
  std::streambuf* target_;
  Clock clock_;
  bool at_line_start_ = true;
};

class StampedLines {
 public:
  explicit StampedLines(std::ostream& stream, StampingBuffer::Clock clock = {});
  ~StampedLines();
  StampedLines(const StampedLines&) = delete;
  StampedLines& operator=(const StampedLines&) = delete;

 private:
  std::ostream& stream_;
  std::streambuf* original_;
  StampingBuffer buffer_;
};

}  // namespace freefloat::common
