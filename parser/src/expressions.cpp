// The resolver's expressions and parameters: numbered, named and predefined ones, vacancy
// (Fanuc), assignments.
#include <fmt/format.h>

#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include "resolver.hpp"

namespace ndcomp::nc::detail {

Predefined predefined_kind(const std::string& name) {
  static const std::unordered_map<std::string, Predefined> kNames{
      {"_x", Predefined::kX},
      {"_y", Predefined::kY},
      {"_z", Predefined::kZ},
      {"_a", Predefined::kA},
      {"_b", Predefined::kB},
      {"_c", Predefined::kC},
      {"_abs_x", Predefined::kAbsX},
      {"_abs_y", Predefined::kAbsY},
      {"_abs_z", Predefined::kAbsZ},
      {"_abs_a", Predefined::kAbsA},
      {"_abs_b", Predefined::kAbsB},
      {"_abs_c", Predefined::kAbsC},
      {"_line", Predefined::kLine},
      {"_call_level", Predefined::kCallLevel},
      {"_task", Predefined::kTask},  // 0: not run by LinuxCNC's task (a preview, as rs274)
      {"_coord_system", Predefined::kCoordSystem},
      {"_motion_mode", Predefined::kMotionMode},
      {"_plane", Predefined::kPlane},
      {"_feed", Predefined::kFeed},
      {"_metric", Predefined::kMetric},
      {"_imperial", Predefined::kImperial},
      {"_absolute", Predefined::kAbsolute},
      {"_incremental", Predefined::kIncremental},
      {"_inverse_time", Predefined::kInverseTime},
      {"_units_per_minute", Predefined::kUnitsPerMinute},
      {"_units_per_rev", Predefined::kUnitsPerRev},
      {"_ijk_absolute_mode", Predefined::kIjkAbsolute},
      {"_current_tool", Predefined::kCurrentTool},
      {"_selected_tool", Predefined::kSelectedTool},
      {"_tool_offset", Predefined::kToolOffset},
      {"_retract_r_plane", Predefined::kRetractRPlane},
      {"_retract_old_z", Predefined::kRetractOldZ}};
  if (const auto it = kNames.find(name); it != kNames.end()) return it->second;
  return name.starts_with('_') ? Predefined::kGlobal : Predefined::kLocal;
}

void Resolver::set_named(const std::string& name, double value) {
  const std::uint32_t id = named_id(name);
  named_[id] = value;
  named_set_[id] = true;
}

double Resolver::eval(std::uint32_t node) {
  const ExprNode& e = p_->exprs[node];
  switch (e.op) {
    case ExprOp::kNumber:
      return e.number;
    case ExprOp::kParameter:
      return read_parameter(parameter_number(e));
    case ExprOp::kNamed: {
      const std::uint32_t id = named_of(e);
      if (named_set_[id]) return named_[id];
      if (const auto v = predefined_value(named_kind_[id])) return *v;
      throw BlockError{e.offset, fmt::format("named parameter #<{}> is used before it is set{}", p_->names[e.name],
                                             stack_.empty() || !stack_.back().oword
                                                 ? ""
                                                 : " (a name without '_' is local to its subroutine)")};
    }
    case ExprOp::kNegate:
      return -eval(e.lhs);
    case ExprOp::kFunction:
      if (e.function == Function::kExists) {
        const ExprNode& parameter = p_->exprs[e.lhs];
        if (parameter.op == ExprOp::kParameter) {
          const double n = eval(parameter.lhs);
          return n >= 1 && n <= kLinuxCncParameters && n == std::floor(n) ? 1.0 : 0.0;
        }
        const std::uint32_t id = named_of(parameter);
        return named_set_[id] || predefined_value(named_kind_[id]) ? 1.0 : 0.0;
      }
      return apply(e, eval(e.lhs));
    case ExprOp::kAtan2:
      return units::rad_to_deg(std::atan2(eval(e.lhs), eval(e.rhs)));
    default:
      break;
  }
  if (e.op == ExprOp::kEqual || e.op == ExprOp::kNotEqual) {
    // Fanuc: EQ and NE tell <vacant> from 0; the other relations read it as 0.
    const bool va = vacant(e.lhs), vb = vacant(e.rhs);
    if (va || vb) return (va && vb) == (e.op == ExprOp::kEqual);
  }
  const double a = eval(e.lhs);
  const double b = eval(e.rhs);
  switch (e.op) {
    case ExprOp::kAdd:
      return a + b;
    case ExprOp::kSubtract:
      return a - b;
    case ExprOp::kMultiply:
      return a * b;
    case ExprOp::kDivide:
      if (b == 0) throw BlockError{e.offset, fmt::format("division by zero ({} / 0)", a)};
      return a / b;
    case ExprOp::kModulo: {
      if (b == 0) throw BlockError{e.offset, fmt::format("MOD by zero ({} MOD 0)", a)};
      double r = std::fmod(a, b);
      if (r < 0) r += std::fabs(b);
      return r;
    }
    case ExprOp::kPower:
      if (a < 0 && b != std::floor(b)) {
        throw BlockError{e.offset, fmt::format("{} ** {} is not a real number", a, b)};
      }
      return std::pow(a, b);
    case ExprOp::kEqual:
      return a == b;
    case ExprOp::kNotEqual:
      return a != b;
    case ExprOp::kGreater:
      return a > b;
    case ExprOp::kGreaterEqual:
      return a >= b;
    case ExprOp::kLess:
      return a < b;
    case ExprOp::kLessEqual:
      return a <= b;
    case ExprOp::kAnd:
      return a != 0 && b != 0;
    case ExprOp::kOr:
      return a != 0 || b != 0;
    case ExprOp::kXor:
      return (a != 0) != (b != 0);
    default:
      break;
  }
  throw BlockError{e.offset, "internal: unknown expression node"};
}

double Resolver::apply(const ExprNode& e, double x) {
  using units::deg_to_rad;
  using units::rad_to_deg;
  auto domain = [&](const char* f) {
    return BlockError{e.offset, fmt::format("{}[{}] is outside the function's domain", f, x)};
  };
  switch (e.function) {
    case Function::kAbs:
      return std::fabs(x);
    case Function::kAcos:
      if (x < -1 || x > 1) throw domain("ACOS");
      return rad_to_deg(std::acos(x));
    case Function::kAsin:
      if (x < -1 || x > 1) throw domain("ASIN");
      return rad_to_deg(std::asin(x));
    case Function::kAtan:
      return rad_to_deg(std::atan(x));
    case Function::kCos:
      return std::cos(deg_to_rad(x));
    case Function::kExp:
      return std::exp(x);
    case Function::kFix:
      return std::floor(x);
    case Function::kFup:
      return std::ceil(x);
    case Function::kLn:
      if (x <= 0) throw domain("LN");
      return std::log(x);
    case Function::kRound:
      return std::round(x);
    case Function::kSin:
      return std::sin(deg_to_rad(x));
    case Function::kSqrt:
      if (x < 0) throw domain("SQRT");
      return std::sqrt(x);
    case Function::kTan:
      return std::tan(deg_to_rad(x));
    case Function::kExists:
      break;  // read in eval: its argument is a name, not a value
  }
  return x;
}

std::optional<double> Resolver::predefined_value(Predefined kind) const {
  const auto in_file_units = [&](const AxisVector& v, int axis) {
    return is_rotary(axis) ? units::rad_to_deg(v[axis]) : v[axis] / unit_scale();
  };
  switch (kind) {
    case Predefined::kLocal:
    case Predefined::kGlobal:
      return std::nullopt;
    case Predefined::kX:
    case Predefined::kY:
    case Predefined::kZ:
    case Predefined::kA:
    case Predefined::kB:
    case Predefined::kC:
      return in_file_units(pos_, static_cast<int>(kind) - static_cast<int>(Predefined::kX));
    case Predefined::kAbsX:
    case Predefined::kAbsY:
    case Predefined::kAbsZ:
    case Predefined::kAbsA:
    case Predefined::kAbsB:
    case Predefined::kAbsC:
      return in_file_units(to_machine(pos_), static_cast<int>(kind) - static_cast<int>(Predefined::kAbsX));
    case Predefined::kLine:
      return p_->blocks[pc_].line;
    case Predefined::kCallLevel:
      return oword_depth();
    case Predefined::kTask:
      return 0;
    case Predefined::kCoordSystem:
      return work_offset_ <= 6 ? 530 + 10 * work_offset_ : 584 + work_offset_;
    case Predefined::kMotionMode:
      return modal_.cycle != 0 ? modal_.cycle : modal_.motion;
    case Predefined::kPlane:
      return modal_.plane == Plane::kXY ? 170 : modal_.plane == Plane::kZX ? 180 : 190;
    case Predefined::kFeed:
      return modal_.feed_mode == FeedMode::kPerMinute     ? modal_.feed * units::kSecondsPerMinute / unit_scale()
             : modal_.feed_mode == FeedMode::kInverseTime ? modal_.feed * units::kSecondsPerMinute
                                                          : modal_.feed / unit_scale();
    case Predefined::kMetric:
      return !modal_.inch;
    case Predefined::kImperial:
      return modal_.inch;
    case Predefined::kAbsolute:
      return !modal_.incremental;
    case Predefined::kIncremental:
      return modal_.incremental;
    case Predefined::kInverseTime:
      return modal_.feed_mode == FeedMode::kInverseTime;
    case Predefined::kUnitsPerMinute:
      return modal_.feed_mode == FeedMode::kPerMinute;
    case Predefined::kUnitsPerRev:
      return modal_.feed_mode == FeedMode::kPerRevolution;
    case Predefined::kIjkAbsolute:
      return modal_.absolute_ijk;
    case Predefined::kCurrentTool:
      return tool_;
    case Predefined::kSelectedTool:
      return next_tool_;
    case Predefined::kToolOffset:
      return modal_.tool_length != ToolLength::kOff;
    case Predefined::kRetractRPlane:
      return modal_.retract_to_r;  // G99 (LinuxCNC's manual swaps the two)
    case Predefined::kRetractOldZ:
      return !modal_.retract_to_r;
  }
  return std::nullopt;
}

int Resolver::parameter_number(const ExprNode& e) {
  const double v = eval(e.lhs);
  const double r = std::round(v);
  if (std::fabs(v - r) > 1e-6 || r < 0 || r > 99999) {
    throw BlockError{e.offset, fmt::format("parameter number {} is not an integer from 0 to "
                                           "99999",
                                           v)};
  }
  return static_cast<int>(r);
}

bool Resolver::vacant(std::uint32_t node) {
  const ExprNode& e = p_->exprs[node];
  if (e.op == ExprOp::kNegate) return vacant(e.lhs);
  if (e.op != ExprOp::kParameter) return false;
  const int number = parameter_number(e);
  if (number == 0) return true;
  const auto it = params_.find(number);
  return it != params_.end() && std::isnan(it->second);
}

std::optional<double> Resolver::quoted(std::uint32_t node, std::uint32_t offset) {
  if (vacant(node)) return std::nullopt;
  const double v = eval(node);
  if (std::isnan(v)) throw BlockError{offset, "the value is not a number"};
  return v;
}

void Resolver::apply_assignments(const Block& b) {
  for (const auto& [target, value] : w_.assignments) {
    const ExprNode& t = p_->exprs[target];
    if (t.op == ExprOp::kNamed) {
      const std::uint32_t id = named_of(t);
      if (predefined_value(named_kind_[id])) {
        throw BlockError{t.offset, fmt::format("#<{}> is a read-only parameter of the controller", p_->names[t.name])};
      }
      if (std::isnan(value)) throw BlockError{t.offset, fmt::format("#<{}> set to a vacant value", p_->names[t.name])};
      named_[id] = value;
      named_set_[id] = true;
    } else {
      const int number = parameter_number(t);
      if (number == 0) throw BlockError{t.offset, "#0 is the null parameter and cannot be set"};
      if (number == kAlarmParameter && macro_b_ && !std::isnan(value)) {
        throw BlockError{t.offset, fmt::format("the program raises alarm {}{}", value, alarm_message(b))};
      }
      params_[number] = value;
    }
  }
}

std::string Resolver::alarm_message(const Block& b) const {
  const std::string_view text = p_->text(b);
  const auto open = text.find('(');
  const auto close = text.find(')', open);
  if (open == std::string_view::npos || close == std::string_view::npos) return "";
  return fmt::format(": {}", text.substr(open + 1, close - open - 1));
}

}  // namespace ndcomp::nc::detail
