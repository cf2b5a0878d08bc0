#include "freefloat/common/log_stamp.hpp"

#include <cstdio>
#include <ctime>

namespace freefloat::common {

std::string iso8601_utc(std::chrono::system_clock::time_point t) {
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
  const std::time_t seconds = static_cast<std::time_t>(ms / 1000);
  std::tm utc{};
  ::gmtime_r(&seconds, &utc);
  char text[64];  // room for any int the format could print
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec,
                static_cast<int>(ms % 1000));
  return text;
}

StampingBuffer::StampingBuffer(std::streambuf* target, Clock clock)
    : target_(target), clock_(clock ? std::move(clock) : Clock(&std::chrono::system_clock::now)) {}

bool StampingBuffer::stamp() {
  if (!at_line_start_) return true;
  at_line_start_ = false;
  const std::string s = iso8601_utc(clock_()) + " ";
  return target_->sputn(s.data(), static_cast<std::streamsize>(s.size())) ==
         static_cast<std::streamsize>(s.size());
}

StampingBuffer::int_type StampingBuffer::overflow(int_type c) {
  if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
  if (!stamp()) return traits_type::eof();
  if (traits_type::eq_int_type(target_->sputc(traits_type::to_char_type(c)), traits_type::eof()))
    return traits_type::eof();
  if (traits_type::to_char_type(c) == '\n') at_line_start_ = true;
  return c;
}

std::streamsize StampingBuffer::xsputn(const char* s, std::streamsize n) {
  std::streamsize done = 0;
  while (done < n) {
    if (!stamp()) return done;
    std::streamsize line = 0;
    while (done + line < n && s[done + line] != '\n') ++line;
    const bool newline = done + line < n;
    const std::streamsize chunk = line + (newline ? 1 : 0);
    if (target_->sputn(s + done, chunk) != chunk) return done;
    done += chunk;
    if (newline) at_line_start_ = true;
  }
  return done;
}

int StampingBuffer::sync() { return target_->pubsync(); }

StampedLines::StampedLines(std::ostream& stream, StampingBuffer::Clock clock)
    : stream_(stream), original_(stream.rdbuf()), buffer_(original_, std::move(clock)) {
  stream_.flush();
  stream_.rdbuf(&buffer_);
}

StampedLines::~StampedLines() {
  stream_.flush();
  stream_.rdbuf(original_);
}

}  // namespace freefloat::common
