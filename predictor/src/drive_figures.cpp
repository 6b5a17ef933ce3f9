#include "ndcomp/predictor/drive_figures.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "ndcomp/core/units.hpp"

namespace ndcomp::pred {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
const double kMinus3dB = 1 / std::sqrt(2.0);
constexpr double kUnbounded = 1e6;  // a response to a unit sine this large has run away

/// The drive's linear part: what a small sine sees (no friction steps, no gap, no saturation).
DriveParameters linear_part(DriveParameters p) {
  p.coulomb_friction = p.static_friction = 0;
  p.backlash = 0;
  p.torque_limit = 0;
  return p;
}

/// Where the response first falls below -3 dB: a geometric grid from a quarter of Kp / 2 pi
/// (up, or down where that is below already), then bisection. `point` nullopt when the response
/// stays above up to `highest`; false when a response runs away.
bool minus_3db_point(const DriveParameters& p, const kin::InterpolatorSettings& s, bool rotary,
                     std::optional<double>& point) {
  const double highest = 0.25 / s.period_s, lowest = 1e-3;  // [Hz]
  constexpr double kGrid = 1.25;
  bool bounded = true;
  auto passes = [&](double f) {
    const double r = position_response(p, s, rotary, f);
    bounded = bounded && std::isfinite(r);
    return r >= kMinus3dB;
  };
  double below = std::min(p.position_gain / kTwoPi / 4, highest), above = below;
  if (passes(below)) {
    while (passes(above)) {
      if (above >= highest) return bounded;  // point stays nullopt: above what the command carries
      below = above;
      above = std::min(above * kGrid, highest);
    }
  } else {
    while (!passes(below)) {
      if (below <= lowest || !bounded) {
        point = below;
        return bounded;
      }
      above = below;
      below = std::max(below / kGrid, lowest);
    }
  }
  while (bounded && above / below > 1 + 1e-5) {
    const double mid = std::sqrt(below * above);
    (passes(mid) ? below : above) = mid;
  }
  point = std::sqrt(below * above);
  return bounded;
}

/// The steady following error on a 1,000 /min ramp; nullopt where it still changes after
/// `longest_s` of motion or outgrows the ramp's travel (not following).
std::optional<double> steady_following_error(const DriveParameters& p, const kin::InterpolatorSettings& s, bool rotary,
                                             double longest_s) {
  const double speed = (rotary ? units::deg_to_rad(1000.0) : 1000.0) / 60;  // [mm/s | rad/s]
  const double period = s.period_s;
  const long check_every = std::max(1L, std::lround(0.5 / period));  // compare every 0.5 s
  const long longest = std::lround(longest_s / period);
  AxisServo servo(p, s, 0, rotary);
  double last = NAN;
  for (long k = 1; k <= longest; ++k) {
    const double command = speed * period * static_cast<double>(k);
    const double error = command - servo.follow(command);
    if (!(std::fabs(error) < command + 1)) return std::nullopt;  // lags its whole travel: not following
    if (k % check_every != 0) continue;
    if (std::fabs(error - last) <= 1e-9 * std::max(1.0, std::fabs(error))) return error;
    last = error;
  }
  return std::nullopt;
}

/// Long enough for the slowest loop a file may hold to settle (Kp 0.1 1/s, a long Tn) [s].
double settle_time(const DriveParameters& p) {
  return std::min(3600.0, 60 + 200 / p.position_gain + 20 * p.integral_time);
}

}  // namespace

double position_response(const DriveParameters& p, const kin::InterpolatorSettings& s, bool rotary,
                         double frequency_hz) {
  // Settle for many loop time constants (and two cycles), then fit a sine over whole cycles.
  const double cycle = 1 / frequency_hz;
  const double settle = std::max({2 * cycle, 20 / p.position_gain, 0.5});
  const double measure = std::ceil(std::max(2.0, 0.5 * frequency_hz)) * cycle;
  const long first = std::lround(settle / s.period_s), count = std::lround(measure / s.period_s);
  AxisServo servo(p, s, 0, rotary);
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (long k = 1; k <= first + count; ++k) {
    const double phase = kTwoPi * frequency_hz * s.period_s * static_cast<double>(k);
    const double x = servo.follow(std::sin(phase));
    if (!(std::fabs(x) < kUnbounded)) return INFINITY;
    if (k <= first) continue;
    const Eigen::Vector3d basis(std::sin(phase), std::cos(phase), 1.0);
    normal += basis * basis.transpose();
    rhs += basis * x;
  }
  const Eigen::Vector3d fit = normal.ldlt().solve(rhs);
  return std::hypot(fit[0], fit[1]);
}

DriveFigures drive_figures(const DriveParameters& p, const kin::InterpolatorSettings& s, bool rotary) {
  DriveFigures f;
  f.following_error_per_1000 = steady_following_error(p, s, rotary, settle_time(p));
  const DriveParameters linear = linear_part(p);
  DriveParameters loop = linear;
  loop.velocity_feedforward = loop.acceleration_feedforward = 0;
  f.stable = f.following_error_per_1000 && minus_3db_point(linear, s, rotary, f.bandwidth_hz) &&
             minus_3db_point(loop, s, rotary, f.loop_bandwidth_hz);
  if (!f.stable) f.bandwidth_hz = f.loop_bandwidth_hz = f.following_error_per_1000 = std::nullopt;
  if (p.stiffness > 0) {
    const double load = p.reflected_load(rotary);
    f.mechanical_mode_hz = std::sqrt(p.stiffness * (1 / p.motor_inertia + 1 / load)) / kTwoPi;
  }
  return f;
}

Expected<void> check_drive_settles(const kin::Machine& m, int axis, const DriveParameters& p) {
  if (steady_following_error(p, m.interpolator, kin::is_rotary(axis), settle_time(p))) return {};
  const kin::ServoValue& gain = *m.servo[axis].find("position_gain");  // required
  return Error::at(m.file, {gain.begin.line, gain.begin.column},
                   fmt::format("axes.{}.servo: the drive's loop does not settle at servo period {:g} s "
                               "(its following error on a 1000 /min ramp keeps changing: an unstable or oscillating "
                               "loop); 'ndcomp machine show' gives its figures",
                               kin::kAxisLetters[axis], m.interpolator.servo_period_s));
}

}  // namespace ndcomp::pred
