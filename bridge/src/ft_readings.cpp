#include "freefloat/bridge/ft_readings.hpp"

#include "csv_text.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace freefloat::bridge {
namespace {

// The columns this reader takes, in the order it stores them.
constexpr std::array<std::string_view, 9> kColumns = {"w_deg", "p_deg", "r_deg", "fx_n", "fy_n",
                                                      "fz_n",  "tx_nm", "ty_nm", "tz_nm"};
constexpr std::string_view kTime = "t_s";

using csv::fail;
using csv::split;
using csv::trim;

// The unit this reader takes for a quantity named `stem` ("w", "fx", ...),
// or "" when the stem is not one of its quantities.
std::string_view unit_of(std::string_view stem) {
  for (const std::string_view c : kColumns)
    if (c.substr(0, c.find('_')) == stem) return c.substr(c.find('_') + 1);
  if (stem == "t") return "s";
  return {};
}

}  // namespace

Eigen::Matrix3d sensor_from_lab(double w_deg, double p_deg, double r_deg) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  const Eigen::Matrix3d lab_from_sensor =
      (Eigen::AngleAxisd(r_deg * kDeg, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(p_deg * kDeg, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(w_deg * kDeg, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  return lab_from_sensor.transpose();
}

namespace {

// Every reading of the file, with its time (NaN without a t_s column).
// `lines_before`: lines of `text` the caller put before the source's own
// (not counted in the line numbers of messages).
std::vector<TimedReading> parse_rows(std::string_view text, std::string_view source,
                                     bool time_required, int lines_before = 0) {
  std::istringstream in{std::string(text)};
  std::string raw;
  int line_no = -lines_before;
  std::vector<int> slot_of_field;  // per field: index into kColumns, -1 for t_s
  std::vector<TimedReading> readings;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string line = trim(raw);
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> fields = split(line);
    if (slot_of_field.empty()) {  // the header
      std::array<bool, kColumns.size()> seen{};
      bool seen_time = false;
      for (const std::string& name : fields) {
        int slot = -2;
        for (std::size_t k = 0; k < kColumns.size(); ++k)
          if (name == kColumns[k]) slot = static_cast<int>(k);
        if (name == kTime) slot = -1;
        if (slot == -2) {
          const std::string stem = name.substr(0, name.find('_'));
          const std::string_view unit = unit_of(stem);
          if (!unit.empty()) {
            fail(source, line_no,
                 "column '" + name + "': this reader takes " + stem + " in " + std::string(unit) +
                     " (name the column " + stem + "_" + std::string(unit) +
                     " and give the values in that unit)");
          }
          std::string known;
          for (const std::string_view c : kColumns) known += std::string(c) + ", ";
          fail(source, line_no,
               "unknown column '" + name + "' (the columns are " + known + "and optionally t_s)");
        }
        if (slot >= 0 ? seen[static_cast<std::size_t>(slot)] : seen_time)
          fail(source, line_no, "column '" + name + "' appears twice");
        (slot >= 0 ? seen[static_cast<std::size_t>(slot)] : seen_time) = true;
        slot_of_field.push_back(slot);
      }
      for (std::size_t k = 0; k < kColumns.size(); ++k)
        if (!seen[k]) fail(source, line_no, "the header has no column " + std::string(kColumns[k]));
      if (time_required && !seen_time)
        fail(source, line_no,
             "the header has no column t_s (a stream of readings needs their times)");
      continue;
    }
    if (fields.size() != slot_of_field.size()) {
      fail(source, line_no,
           std::to_string(fields.size()) + " fields, the header names " +
               std::to_string(slot_of_field.size()));
    }
    std::array<double, kColumns.size()> v{};
    double t = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t f = 0; f < fields.size(); ++f) {
      const int slot = slot_of_field[f];
      const std::string& s = fields[f];
      double x = 0.0;
      const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
      const std::string column =
          slot >= 0 ? std::string(kColumns[static_cast<std::size_t>(slot)]) : std::string(kTime);
      if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(x)) {
        fail(source, line_no, column + " is '" + s + "', not a finite number");
      }
      if (slot < 0) {
        t = x;
        continue;
      }
      v[static_cast<std::size_t>(slot)] = x;
      const double limit = slot < 3 ? 360.0 : slot < 6 ? 1e4 : 1e3;
      if (std::abs(x) > limit) {
        fail(source, line_no,
             column + " is " + s + ", beyond +-" +
                 (slot < 3   ? std::string("360 degrees")
                  : slot < 6 ? std::string("10 000 N (mN?)")
                             : std::string("1 000 N·m (N·mm?)")));
      }
    }
    if (time_required && !readings.empty() && !(t > readings.back().t)) {
      std::ostringstream m;
      m << "t_s " << t << " does not follow " << readings.back().t
        << " (the times of a stream must increase from line to line)";
      fail(source, line_no, m.str());
    }
    TimedReading r{.t = t, .reading = {}};
    r.reading.R_sensor_from_inertial = sensor_from_lab(v[0], v[1], v[2]);
    r.reading.wrench.force = Eigen::Vector3d(v[3], v[4], v[5]);
    r.reading.wrench.moment = Eigen::Vector3d(v[6], v[7], v[8]);
    readings.push_back(r);
  }
  if (slot_of_field.empty()) fail(source, line_no, "no header line (and no readings)");
  if (readings.empty()) fail(source, line_no, "a header but no readings");
  return readings;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open the readings file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

std::vector<GravityReading> parse_ft_readings_csv(std::string_view text, std::string_view source) {
  std::vector<GravityReading> out;
  for (const TimedReading& r : parse_rows(text, source, false)) out.push_back(r.reading);
  return out;
}

std::vector<GravityReading> read_ft_readings_csv(const std::string& path) {
  return parse_ft_readings_csv(read_text(path), path);
}

std::vector<TimedReading> parse_timed_ft_readings_csv(std::string_view text,
                                                      std::string_view source) {
  return parse_rows(text, source, true);
}

std::vector<TimedReading> read_timed_ft_readings_csv(const std::string& path) {
  return parse_timed_ft_readings_csv(read_text(path), path);
}

std::vector<TimedReading> parse_readings_datagram(std::string_view text, std::string_view source) {
  return parse_rows(std::string(kStreamHeader) + "\n" + std::string(text), source, true, 1);
}

}  // namespace freefloat::bridge
