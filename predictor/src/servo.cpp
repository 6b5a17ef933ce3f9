#include "ndcomp/predictor/servo.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "ndcomp/core/units.hpp"

namespace ndcomp::pred {
namespace {

enum class Range { kPositive, kNonNegative, kFraction, kSwitch };
enum class Axes { kBoth, kLinear, kRotary };

struct Key {
  std::string_view name;
  double DriveParameters::*member;
  const char* unit_linear;
  const char* unit_rotary;
  Range range;
  bool required;
  Axes axes = Axes::kBoth;
  bool angle = false;                  ///< degrees in the file on a rotary axis
  ParameterRange fit{0, 0, 0, false};  ///< for identification, file units
  /// What a real drive can have, file units: a value other than 0 outside it is refused (a
  /// motor inertia of 1e-300 gave NaN in every sample).
  double least = 0, most = 0;
};

// clang-format off
const Key kKeys[] = {
  {"position_gain", &DriveParameters::position_gain, "1/s", "1/s", Range::kPositive, true, Axes::kBoth, false, {0.5, 2000, 30, true}, 0.1, 10000},
  {"velocity_feedforward", &DriveParameters::velocity_feedforward, "-", "-", Range::kFraction, false, Axes::kBoth, false, {0, 1.5, 0.5, true}, 0, 1.5},
  {"acceleration_feedforward", &DriveParameters::acceleration_feedforward, "-", "-", Range::kFraction, false, Axes::kBoth, false, {0, 1.5, 0.5, true}, 0, 1.5},
  {"velocity_gain", &DriveParameters::velocity_gain, "N m s/rad", "N m s/rad", Range::kPositive, true, Axes::kBoth, false, {1e-6, 1e4, 1, true}, 1e-09, 1e+06},
  {"integral_time", &DriveParameters::integral_time, "s", "s", Range::kNonNegative, false, Axes::kBoth, false, {1e-4, 10, 0.01, true}, 1e-05, 1000},
  {"current_time_constant", &DriveParameters::current_time_constant, "s", "s", Range::kNonNegative, false, Axes::kBoth, false, {0, 0.1, 5e-4, true}, 1e-06, 1},
  {"torque_limit", &DriveParameters::torque_limit, "N m", "N m", Range::kNonNegative, false, Axes::kBoth, false, {0, 0, 0, false}, 1e-06, 1e+06},
  {"motor_inertia", &DriveParameters::motor_inertia, "kg m^2", "kg m^2", Range::kPositive, true, Axes::kBoth, false, {1e-7, 100, 1e-3, true}, 1e-08, 1000},
  {"load_mass", &DriveParameters::load, "kg", "", Range::kNonNegative, false, Axes::kLinear, false, {0, 1e5, 100, true}, 0.001, 1e+06},
  {"load_inertia", &DriveParameters::load, "", "kg m^2", Range::kNonNegative, false, Axes::kRotary, false, {0, 1e5, 1, true}, 1e-09, 1e+06},
  {"screw_lead", &DriveParameters::ratio, "mm", "", Range::kPositive, true, Axes::kLinear, false, {0, 0, 0, false}, 0.01, 10000},
  {"gear_ratio", &DriveParameters::ratio, "", "-", Range::kPositive, true, Axes::kRotary, false, {0, 0, 0, false}, 0.001, 1e+06},
  {"viscous_friction", &DriveParameters::viscous_friction, "N m s/rad", "N m s/rad", Range::kNonNegative, false, Axes::kBoth, false, {0, 100, 0.005, true}, 1e-09, 10000},
  {"coulomb_friction", &DriveParameters::coulomb_friction, "N m", "N m", Range::kNonNegative, false, Axes::kBoth, false, {0, 1000, 0.1, true}, 1e-09, 100000},
  {"static_friction", &DriveParameters::static_friction, "N m", "N m", Range::kNonNegative, false, Axes::kBoth, false, {0, 1000, 0.1, true}, 1e-09, 100000},
  {"stribeck_velocity", &DriveParameters::stribeck_velocity, "rad/s", "rad/s", Range::kPositive, false, Axes::kBoth, false, {1e-3, 1e3, 1, true}, 1e-06, 1e+06},
  {"backlash", &DriveParameters::backlash, "mm", "deg", Range::kNonNegative, false, Axes::kBoth, true, {0, 1, 0.001, true}, 1e-09, 10},
  {"stiffness", &DriveParameters::stiffness, "N m/rad", "N m/rad", Range::kNonNegative, false, Axes::kBoth, false, {1, 1e8, 500, true}, 0.001, 1e+12},
  {"damping", &DriveParameters::damping, "N m s/rad", "N m s/rad", Range::kNonNegative, false, Axes::kBoth, false, {0, 1e4, 0.05, true}, 1e-09, 1e+08},
  {"position_feedback", &DriveParameters::position_feedback, "0 motor, 1 load", "0 motor, 1 load", Range::kSwitch, false, Axes::kBoth, false, {0, 0, 0, false}, 0, 1},
  {"delay", &DriveParameters::delay, "s", "s", Range::kNonNegative, false, Axes::kBoth, false, {0, 0, 0, false}, 1e-06, 1},
};
// clang-format on

const Key* find_key(std::string_view name) {
  for (const Key& k : kKeys) {
    if (k.name == name) return &k;
  }
  return nullptr;
}

bool applies(const Key& k, bool rotary) { return k.axes == Axes::kBoth || (k.axes == Axes::kRotary) == rotary; }

double sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }

/// One step of a body with Coulomb/Stribeck friction that sticks: `applied` is every other
/// torque on it, `dt_j` the step over its inertia. A body at rest stays there while the applied
/// torque is within breakaway, and a velocity that would cross zero within the step stops at
/// zero instead.
double friction_step(double omega, double applied, double dt_j, double fc, double fs, double inverse_stribeck) {
  if (fs == 0) return omega + dt_j * applied;
  if (omega == 0) {
    if (std::fabs(applied) <= fs) return 0;
    const double next = dt_j * (applied - sign(applied) * fs);
    return sign(next) == sign(applied) ? next : 0;
  }
  const double x = omega * inverse_stribeck;
  const double stribeck = x * x < 40 ? (fs - fc) * std::exp(-x * x) : 0;  // e^-40: nothing
  const double next = omega + dt_j * (applied - (fc + stribeck) * sign(omega));
  return sign(next) == sign(omega) ? next : 0;
}

}  // namespace

const std::vector<std::string_view>& servo_keys() {
  static const std::vector<std::string_view> keys = [] {
    std::vector<std::string_view> k;
    for (const Key& key : kKeys) k.push_back(key.name);
    return k;
  }();
  return keys;
}

std::string_view parameter_unit(std::string_view key, bool rotary) {
  const Key* k = find_key(key);
  return k ? (rotary ? k->unit_rotary : k->unit_linear) : "";
}

std::optional<ParameterRange> parameter_range(std::string_view key, bool rotary) {
  const Key* k = find_key(key);
  if (!k || !applies(*k, rotary) || !k->fit.fittable) return std::nullopt;
  return k->fit;
}

void set_parameter(DriveParameters& p, std::string_view key, double file_value, bool rotary) {
  const Key* k = find_key(key);
  if (!k) return;
  p.*(k->member) = k->angle && rotary ? units::deg_to_rad(file_value) : file_value;
}

double get_parameter(const DriveParameters& p, std::string_view key, bool rotary) {
  const Key* k = find_key(key);
  if (!k) return 0;
  const double v = p.*(k->member);
  return k->angle && rotary ? units::rad_to_deg(v) : v;
}

Expected<std::optional<DriveParameters>> drive_parameters(const kin::Machine& m, int axis) {
  const kin::ServoTable& t = m.servo[axis];
  if (t.values.empty()) return std::optional<DriveParameters>{};
  const bool rotary = kin::is_rotary(axis);
  const std::string prefix = fmt::format("axes.{}.servo.", kin::kAxisLetters[axis]);
  DriveParameters p;
  auto fail = [&](const kin::ServoValue& v, const std::string& what) {
    return Error::at(m.file, {v.begin.line, v.begin.column}, fmt::format("{}{}: {}", prefix, v.name, what));
  };
  for (const kin::ServoValue& v : t.values) {
    const Key* k = find_key(v.name);
    if (!k || !applies(*k, rotary)) {
      std::string known;
      for (const Key& key : kKeys) {
        if (applies(key, rotary)) known += (known.empty() ? "" : ", ") + std::string(key.name);
      }
      return fail(v,
                  fmt::format("not a servo parameter of a {} axis (known: {})", rotary ? "rotary" : "linear", known));
    }
    if (v.values.size() != 1) return fail(v, "must be one number");
    const double x = v.values[0];
    const char* unit = rotary ? k->unit_rotary : k->unit_linear;
    const bool ok = k->range == Range::kPositive      ? x > 0
                    : k->range == Range::kNonNegative ? x >= 0
                    : k->range == Range::kFraction    ? x >= 0 && x <= 1.5
                                                      : x == 0 || x == 1;
    if (!ok) {
      const char* want = k->range == Range::kPositive      ? "positive"
                         : k->range == Range::kNonNegative ? "zero or positive"
                         : k->range == Range::kFraction    ? "from 0 to 1.5"
                                                           : "0 or 1";
      return fail(v, fmt::format("must be {} [{}], got {}", want, unit, x));
    }
    const bool bounded = k->range == Range::kPositive || k->range == Range::kNonNegative;
    if (bounded && x != 0 && (x < k->least || x > k->most)) {
      return fail(v, fmt::format("must be from {:g} to {:g}{} [{}] on a real drive, got {:g}", k->least, k->most,
                                 k->range == Range::kNonNegative ? " (or 0)" : "", unit, x));
    }
    set_parameter(p, v.name, x, rotary);
  }
  for (const Key& k : kKeys) {
    if (k.required && applies(k, rotary) && !t.find(k.name)) {
      return Error::at(m.file, {},
                       fmt::format("{}{}: missing ({})", prefix, k.name, rotary ? k.unit_rotary : k.unit_linear));
    }
  }
  if (const kin::ServoValue* s = t.find("static_friction"); s && p.static_friction < p.coulomb_friction) {
    return fail(*s, fmt::format("{} N m is below coulomb_friction {} N m", p.static_friction, p.coulomb_friction));
  }
  if (p.stiffness > 0 && p.load == 0) {
    return fail(*t.find("stiffness"), "a two-mass drive needs its load (load_mass or load_inertia)");
  }
  return std::optional<DriveParameters>{p};
}

double DriveParameters::transmission(bool rotary) const { return rotary ? 1 / ratio : ratio / (2 * std::numbers::pi); }

double DriveParameters::reflected_load(bool rotary) const {
  const double r = transmission(rotary);
  return rotary ? load * r * r : load * (r / 1000) * (r / 1000);  // mm -> m
}

Drive::Drive(const DriveParameters& p, double servo_period_s, double position, bool rotary)
    : p_(p), dt_(servo_period_s), r_(p.transmission(rotary)), load_(p.reflected_load(rotary)) {
  // Everything a step divides by, once.
  c_.inverse_r = 1 / r_;
  c_.half_gap = p.backlash / r_ / 2;
  c_.decay = p.current_time_constant > 0 ? std::exp(-dt_ / p.current_time_constant) : 0;
  c_.dt_motor = dt_ / p.motor_inertia;
  c_.dt_total = dt_ / (p.motor_inertia + load_);
  c_.dt_load = load_ > 0 ? dt_ / load_ : 0;
  c_.integral_gain = p.integral_time > 0 ? p.velocity_gain / p.integral_time : 0;
  c_.acceleration_torque = p.acceleration_feedforward * (p.motor_inertia + load_) / r_;
  c_.coulomb = p.coulomb_friction;
  c_.breakaway = std::max(p.static_friction, p.coulomb_friction);
  c_.inverse_stribeck = 1 / p.stribeck_velocity;
  theta_motor_ = theta_load_ = position / r_;
}

void Drive::mechanics(double torque) {
  const double half = c_.half_gap;
  if (p_.stiffness == 0) {
    // Rigid: one body; the load follows the motor across the backlash gap.
    const double applied = torque - p_.viscous_friction * omega_motor_;
    omega_motor_ = friction_step(omega_motor_, applied, c_.dt_total, c_.coulomb, c_.breakaway, c_.inverse_stribeck);
    theta_motor_ += omega_motor_ * dt_;
    if (theta_motor_ - theta_load_ > half) theta_load_ = theta_motor_ - half;
    if (theta_motor_ - theta_load_ < -half) theta_load_ = theta_motor_ + half;
    omega_load_ = omega_motor_;
    return;
  }
  // Two masses: the spring and damper act once the gap is closed; friction at the load
  // (guideways, table bearings), viscous friction at the motor.
  const double d = theta_motor_ - theta_load_;
  const double engaged = d > half ? d - half : (d < -half ? d + half : 0);
  const double coupling =
      engaged != 0 || half == 0 ? p_.stiffness * engaged + p_.damping * (omega_motor_ - omega_load_) : 0;
  omega_motor_ += c_.dt_motor * (torque - p_.viscous_friction * omega_motor_ - coupling);
  omega_load_ = friction_step(omega_load_, coupling, c_.dt_load, c_.coulomb, c_.breakaway, c_.inverse_stribeck);
  theta_motor_ += omega_motor_ * dt_;
  theta_load_ += omega_load_ * dt_;
}

void Drive::step_torque(double torque_command) {
  torque_ = torque_command + (torque_ - torque_command) * c_.decay;
  mechanics(torque_);
}

void Drive::step_velocity(double motor_velocity, double torque_feedforward) {
  const double e = motor_velocity - omega_motor_;
  const double before = integral_;
  integral_ += e * dt_;
  double command = p_.velocity_gain * e + c_.integral_gain * integral_ + torque_feedforward;
  if (p_.torque_limit > 0 && std::fabs(command) > p_.torque_limit) {
    command = std::clamp(command, -p_.torque_limit, p_.torque_limit);
    if (std::fabs(integral_) > std::fabs(before)) integral_ = before;  // no wind-up
  }
  step_torque(command);
}

double Drive::step(double command, double command_velocity, double command_acceleration) {
  const double measured = p_.position_feedback != 0 ? load_position() : motor_position();
  const double speed = p_.position_gain * (command - measured) + p_.velocity_feedforward * command_velocity;
  step_velocity(speed * c_.inverse_r, c_.acceleration_torque * command_acceleration);
  return p_.position_feedback != 0 ? load_position() : motor_position();
}

AxisServo::AxisServo(const DriveParameters& p, const kin::InterpolatorSettings& s, double position, bool rotary)
    : drive_(p, s.servo_period_s, position, rotary),
      substeps_(std::max(1, static_cast<int>(std::lround(s.period_s / s.servo_period_s)))),
      period_(s.period_s),
      previous_(position),
      delayed_(static_cast<std::size_t>(std::lround(p.delay / s.period_s)), position) {}

double AxisServo::follow(double command) {
  if (!delayed_.empty()) {
    delayed_.push_back(command);
    command = delayed_.front();
    delayed_.pop_front();
  }
  const double velocity = (command - previous_) / period_;
  const double acceleration = (velocity - previous_velocity_) / period_;
  const double increment = (command - previous_) / substeps_;
  for (int j = 0; j < substeps_; ++j) drive_.step(previous_ + increment * j, velocity, acceleration);
  previous_ = command;
  previous_velocity_ = velocity;
  return drive_.load_position();
}

}  // namespace ndcomp::pred
