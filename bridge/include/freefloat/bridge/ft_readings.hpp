// Force/torque sensor readings from a CSV file, for identifying the payload
// on robot B's wrist sensor (gravity.hpp, thesis §7.3; docs/bridge.md
// "F/T readings").
//
//   std::vector<GravityReading> r = read_ft_readings_csv("poses.csv");
//   PayloadFit fit = identify_payload(r);
//
// Format: one header line naming the columns, then one line per static
// reading; `#` starts a comment line. The columns, in any order (the unit
// is part of the name, so a file in other units is refused, not misread):
//   w_deg, p_deg, r_deg    the sensor frame's orientation in the lab frame as
//                          FANUC's W, P, R (fixed-axis X, Y, Z angles, deg):
//                          R_lab_from_sensor = Rz(r) Ry(p) Rx(w)
//   fx_n, fy_n, fz_n       force on the sensor, N, sensor frame
//   tx_nm, ty_nm, tz_nm    moment on the sensor, N·m, sensor frame
//   t_s                    time of the reading, s: optional for the static
//                          poses of payload-id, required for a stream
//                          (parse_timed_ft_readings_csv: strictly increasing)
#pragma once

#include "freefloat/bridge/gravity.hpp"

#include <string>
#include <string_view>
#include <vector>

namespace freefloat::bridge {

// Throws std::invalid_argument naming the source, line and column: a
// missing, repeated or unknown column (a known quantity in another unit
// gets the unit this reader takes), a line with another number of fields,
// a value that is not a finite number, an angle beyond ±360°, a force
// beyond ±10 kN or a moment beyond ±1 kN·m (a file in mN or N·mm), or no
// reading at all.
std::vector<GravityReading> parse_ft_readings_csv(std::string_view text, std::string_view source);
std::vector<GravityReading> read_ft_readings_csv(const std::string& path);

// A reading and when it was taken (s).
struct TimedReading {
  double t = 0.0;
  GravityReading reading;
};

// As parse_ft_readings_csv, for a stream in time: the t_s column is
// required and must increase strictly from line to line (else
// std::invalid_argument naming the line).
std::vector<TimedReading> parse_timed_ft_readings_csv(std::string_view text,
                                                      std::string_view source);
std::vector<TimedReading> read_timed_ft_readings_csv(const std::string& path);

// The columns of a readings stream, in this order (READINGS.csv's header).
inline constexpr std::string_view kStreamHeader =
    "t_s,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm";
// One datagram of a readings stream (`bridge serve --readings-udp`): rows
// in kStreamHeader's order, no header; checked as parse_timed_ft_readings_csv
// checks a file, the messages naming `source` and the datagram's own lines.
std::vector<TimedReading> parse_readings_datagram(std::string_view text, std::string_view source);

// R_sensor_from_inertial of FANUC W, P, R angles in degrees (the
// transpose of Rz(r) Ry(p) Rx(w)).
Eigen::Matrix3d sensor_from_lab(double w_deg, double p_deg, double r_deg);

}  // namespace freefloat::bridge
