#pragma once
/// Unit factors. Files use mm, degrees, seconds and mm/min; inside ndcomp everything is mm,
/// radians and seconds. Only readers and writers convert, and only through these constants.

#include <numbers>

namespace ndcomp::units {

inline constexpr double kMmPerInch = 25.4;
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;
inline constexpr double kSecondsPerMinute = 60.0;

constexpr double deg_to_rad(double deg) { return deg * kRadPerDeg; }
constexpr double rad_to_deg(double rad) { return rad * kDegPerRad; }

}  // namespace ndcomp::units
