// Machine files (TOML, read with toml++): chains, tool length, axis limits, servo tables.
#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "ndcomp/core/files.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/kinematics/machine.hpp"

namespace ndcomp::kin {
namespace {

/// Bound on every number of a machine file: a length of 1000 km, an angle of 10^9 deg; larger
/// values are typing errors and would only overflow later.
constexpr double kLargest = 1e9;

SourceLocation where(const toml::node& n) {
  return {static_cast<std::uint32_t>(n.source().begin.line), static_cast<std::uint32_t>(n.source().begin.column)};
}

int axis_index(char letter) {
  for (int i = 0; i < kAxisCount; ++i) {
    if (kAxisLetters[i] == letter) return i;
  }
  return -1;
}

std::string describe(const toml::node& n) {
  if (auto s = n.value<std::string>()) return fmt::format("\"{}\"", *s);
  if (auto d = n.value<double>()) return fmt::format("{}", *d);
  if (auto b = n.value<bool>()) return *b ? "true" : "false";
  if (n.is_table()) return "a table";
  if (n.is_array()) return "an array";
  return "a value of another type";
}

class Reader {
 public:
  Reader(const std::string& file, Diagnostics& d) : file_(file), d_(d) {}

  std::optional<Machine> read(const toml::table& root) {
    Machine m;
    m.file = file_;
    allow_keys(root, "",
               {"name", "description", "tool_length", "workpiece_chain", "tool_chain", "axes", "interpolator",
                "dialect", "tools"});
    m.name = string(root, "name", "", true).value_or("");
    if (const toml::node* n = root.get("name")) {
      const auto& r = n->source();
      m.name_begin = where(*n);
      m.name_end = {static_cast<std::uint32_t>(r.end.line), static_cast<std::uint32_t>(r.end.column)};
    }
    m.description = string(root, "description", "", false).value_or("");
    m.tool_length_mm = number(root, "tool_length", "", "mm", Check::kNonNegative).value_or(0);
    std::array<SourceLocation, kAxisCount> driven_at{};
    m.workpiece_chain = chain(root, "workpiece_chain", m, driven_at);
    m.tool_chain = chain(root, "tool_chain", m, driven_at);
    axes(root, m, driven_at);
    interpolator(root, m);
    dialect(root, m);
    tools(root, m);
    if (d_.has_errors()) return std::nullopt;
    m.rotary = rotary_product(m);
    m.z_away_sign = z_away_sign(m);
    return m;
  }

 private:
  enum class Check { kAny, kPositive, kNonNegative };

  void error(SourceLocation at, std::string message) { d_.error(at, std::move(message)); }

  void allow_keys(const toml::table& t, const std::string& prefix, std::initializer_list<std::string_view> allowed) {
    for (const auto& [key, node] : t) {
      if (std::find(allowed.begin(), allowed.end(), key.str()) == allowed.end()) {
        error(where(node), fmt::format("{}{}: unknown key", prefix, key.str()));
      }
    }
  }

  std::optional<std::string> string(const toml::table& t, std::string_view key, const std::string& prefix,
                                    bool required) {
    const toml::node* n = t.get(key);
    if (!n) {
      if (required) error(where(t), fmt::format("{}{}: missing", prefix, key));
      return std::nullopt;
    }
    if (auto s = n->value<std::string>()) return *s;
    error(where(*n), fmt::format("{}{}: must be a string, got {}", prefix, key, describe(*n)));
    return std::nullopt;
  }

  std::optional<double> number(const toml::table& t, std::string_view key, const std::string& prefix,
                               std::string_view unit, Check check, bool required = true) {
    const toml::node* n = t.get(key);
    if (!n) {
      if (required) error(where(t), fmt::format("{}{}: missing ({})", prefix, key, unit));
      return std::nullopt;
    }
    const auto v = (n->is_integer() || n->is_floating_point()) ? n->value<double>() : std::nullopt;
    if (!v || !std::isfinite(*v)) {
      error(where(*n), fmt::format("{}{}: must be a finite number [{}], got {}", prefix, key, unit, describe(*n)));
      return std::nullopt;
    }
    if (std::fabs(*v) > kLargest) {
      error(where(*n),
            fmt::format("{}{}: {} {} is beyond any machine (at most {:g})", prefix, key, *v, unit, kLargest));
      return std::nullopt;
    }
    if ((check == Check::kPositive && *v <= 0) || (check == Check::kNonNegative && *v < 0)) {
      error(where(*n), fmt::format("{}{}: must be {} [{}], got {}", prefix, key,
                                   check == Check::kPositive ? "positive" : "zero or positive", unit, *v));
      return std::nullopt;
    }
    return v;
  }

  /// "x", "-y", ... -> direction index and sign.
  bool direction(const toml::node& n, const std::string& prefix, ChainElement& e) {
    const auto s = n.value<std::string>();
    if (s && (s->size() == 1 || (s->size() == 2 && (*s)[0] == '-'))) {
      const char c = s->back();
      if (c == 'x' || c == 'y' || c == 'z') {
        e.direction = c - 'x';
        e.sign = s->size() == 2 ? -1.0 : 1.0;
        return true;
      }
    }
    error(where(n), fmt::format("{}: direction must be \"x\", \"y\", \"z\" or \"-x\", \"-y\", \"-z\", "
                                "got {}",
                                prefix, describe(n)));
    return false;
  }

  std::vector<ChainElement> chain(const toml::table& root, std::string_view key, Machine& m,
                                  std::array<SourceLocation, kAxisCount>& driven_at) {
    std::vector<ChainElement> out;
    const toml::node* n = root.get(key);
    if (!n) {
      error(where(root), fmt::format("{}: missing (a list of transforms; may be empty)", key));
      return out;
    }
    const toml::array* list = n->as_array();
    if (!list) {
      error(where(*n), fmt::format("{}: must be an array of tables, got {}", key, describe(*n)));
      return out;
    }
    for (std::size_t i = 0; i < list->size(); ++i) {
      const std::string prefix = fmt::format("{}[{}]", key, i);
      const toml::table* t = (*list)[i].as_table();
      if (!t) {
        error(where((*list)[i]), fmt::format("{}: must be a table such as {{ translate = \"x\", "
                                             "axis = \"X\" }}",
                                             prefix));
        continue;
      }
      allow_keys(*t, prefix + ".", {"translate", "rotate", "axis", "angle"});
      ChainElement e;
      e.where = where(*t);
      const toml::node* tr = t->get("translate");
      const toml::node* ro = t->get("rotate");
      if ((tr != nullptr) == (ro != nullptr)) {
        error(where(*t), fmt::format("{}: needs exactly one of translate and rotate", prefix));
        continue;
      }
      const toml::node* ax = t->get("axis");
      e.kind = tr ? ChainElement::Kind::kTranslate : ChainElement::Kind::kRotate;
      if (tr && tr->is_array()) {  // fixed offset [x, y, z]
        const toml::array& a = *tr->as_array();
        bool ok = a.size() == 3;
        for (std::size_t k = 0; ok && k < 3; ++k) {
          const auto v = (a[k].is_integer() || a[k].is_floating_point()) ? a[k].value<double>() : std::nullopt;
          ok = v && std::isfinite(*v) && std::fabs(*v) <= kLargest;
          if (ok) e.offset[static_cast<Eigen::Index>(k)] = *v;
        }
        if (!ok)
          error(where(*tr), fmt::format("{}.translate: a fixed offset is three finite numbers [mm] of at most {:g}",
                                        prefix, kLargest));
        if (ax)
          error(where(*ax),
                fmt::format("{}.axis: a fixed offset [x, y, z] is not driven; use translate = \"x\" with an axis",
                            prefix));
        out.push_back(e);
        continue;
      }
      if (!direction(tr ? *tr : *ro, prefix + (tr ? ".translate" : ".rotate"), e)) continue;
      const toml::node* angle = t->get("angle");
      if (ax && angle) {
        error(where(*angle), fmt::format("{}: a driven rotation takes no fixed angle", prefix));
        continue;
      }
      if (!ax) {
        if (tr) {
          error(where(*t), fmt::format("{}: translate = \"{}\" needs the axis that drives it (or "
                                       "give a fixed offset [x, y, z])",
                                       prefix, tr->value_or(std::string())));
          continue;
        }
        if (!angle) {
          error(where(*t), fmt::format("{}: rotate needs an axis or a fixed angle [deg]", prefix));
          continue;
        }
        const auto deg = number(*t, "angle", prefix + ".", "deg", Check::kAny);
        if (deg) e.angle_rad = units::deg_to_rad(*deg);
        out.push_back(e);
        continue;
      }
      const auto letter = ax->value<std::string>();
      const int index = letter && letter->size() == 1 ? axis_index((*letter)[0]) : -1;
      if (index < 0) {
        error(where(*ax), fmt::format("{}.axis: unknown axis name {}; axes are X Y Z A B C", prefix, describe(*ax)));
        continue;
      }
      if (tr && is_rotary(index)) {
        error(where(*ax), fmt::format("{}: rotary axis {} cannot drive a translation", prefix, *letter));
        continue;
      }
      if (ro && !is_rotary(index)) {
        error(where(*ax), fmt::format("{}: linear axis {} cannot drive a rotation", prefix, *letter));
        continue;
      }
      if (m.has_axis[index]) {
        error(where(*ax),
              fmt::format("{}: axis {} already drives the element at line {}", prefix, *letter, driven_at[index].line));
        continue;
      }
      m.has_axis[index] = true;
      driven_at[index] = e.where;
      e.axis = index;
      if (is_rotary(index)) {
        if (m.rotary_axes[0] < 0)
          m.rotary_axes[0] = index;
        else
          m.rotary_axes[1] = index;
      }
      out.push_back(e);
    }
    return out;
  }

  void axes(const toml::table& root, Machine& m, const std::array<SourceLocation, kAxisCount>& driven_at) {
    const toml::node* n = root.get("axes");
    const toml::table* t = n ? n->as_table() : nullptr;
    if (!t) {
      error(n ? where(*n) : where(root), "axes: missing table of [axes.X] ... [axes.C]");
      return;
    }
    std::array<bool, kAxisCount> listed{};
    for (const auto& [key, node] : *t) {
      const std::string name(key.str());
      const int index = name.size() == 1 ? axis_index(name[0]) : -1;
      if (index < 0) {
        error(where(node), fmt::format("axes.{}: unknown axis name; axes are X Y Z A B C", name));
        continue;
      }
      listed[index] = true;
      if (!m.has_axis[index]) {
        error(where(node), fmt::format("axes.{}: no chain element is driven by {}", name, name));
        continue;
      }
      const toml::table* a = node.as_table();
      if (!a) {
        error(where(node), fmt::format("axes.{}: must be a table", name));
        continue;
      }
      read_axis(*a, index, m.limits[index], m.servo[index]);
    }
    for (int i = 0; i < kAxisCount; ++i) {
      if (m.has_axis[i] && !listed[i]) {
        error(driven_at[i], fmt::format("axis {} drives a chain element but has no [axes.{}] table", kAxisLetters[i],
                                        kAxisLetters[i]));
      }
    }
    for (int i : {kX, kY, kZ}) {
      if (!m.has_axis[i])
        error(where(root), fmt::format("the chains do not drive axis {}; ndcomp machines "
                                       "have X Y Z and two rotary axes",
                                       kAxisLetters[i]));
    }
    if (m.rotary_axes[1] < 0) {
      error(where(root),
            fmt::format("the chains drive {} rotary axes; ndcomp machines have two", m.rotary_axes[0] < 0 ? 0 : 1));
    }
  }

  void read_axis(const toml::table& a, int index, AxisLimits& l, ServoTable& servo) {
    const bool rotary = is_rotary(index);
    const std::string prefix = fmt::format("axes.{}.", kAxisLetters[index]);
    allow_keys(a, prefix, {"min", "max", "continuous", "velocity", "acceleration", "jerk", "servo"});
    const double scale = rotary ? units::kRadPerDeg : 1.0;
    const char* u = rotary ? "deg" : "mm";
    if (const toml::node* c = a.get("continuous")) {
      if (!rotary)
        error(where(*c), fmt::format("{}continuous: only a rotary axis can be continuous", prefix));
      else if (!c->is_boolean())
        error(where(*c), fmt::format("{}continuous: must be true or false, got {}", prefix, describe(*c)));
      else
        l.continuous = *c->value<bool>();
    }
    if (!l.continuous) {
      const auto lo = number(a, "min", prefix, u, Check::kAny);
      const auto hi = number(a, "max", prefix, u, Check::kAny);
      if (lo && hi && *hi <= *lo) {
        error(where(*a.get("max")), fmt::format("{}max: {} {} must exceed min {} {}", prefix, *hi, u, *lo, u));
      }
      l.min = lo.value_or(0) * scale;
      l.max = hi.value_or(0) * scale;
    } else if (a.get("min") || a.get("max")) {
      error(where(a), fmt::format("{}: a continuous axis has no min/max", prefix));
    }
    const std::string v = fmt::format("{}/s", u), acc = fmt::format("{}/s^2", u), j = fmt::format("{}/s^3", u);
    l.velocity = number(a, "velocity", prefix, v, Check::kPositive).value_or(0) * scale;
    l.acceleration = number(a, "acceleration", prefix, acc, Check::kPositive).value_or(0) * scale;
    l.jerk = number(a, "jerk", prefix, j, Check::kPositive).value_or(0) * scale;
    if (const toml::node* s = a.get("servo")) {
      const toml::table* st = s->as_table();
      if (!st) {
        error(where(*s), fmt::format("{}servo: must be a table of numbers", prefix));
        return;
      }
      for (const auto& [key, node] : *st) {
        std::vector<double> values;
        bool ok = true;
        auto take = [&](const toml::node& x) {
          const auto d = (x.is_integer() || x.is_floating_point()) ? x.value<double>() : std::nullopt;
          if (d && std::isfinite(*d))
            values.push_back(*d);
          else
            ok = false;
        };
        if (const toml::array* arr = node.as_array()) {
          for (const auto& x : *arr) take(x);
        } else {
          take(node);
        }
        if (!ok) {
          error(where(node), fmt::format("{}servo.{}: must be a finite number or a list of them, got {}", prefix,
                                         key.str(), describe(node)));
        }
        const auto& r = node.source();
        servo.values.push_back({std::string(key.str()),
                                std::move(values),
                                where(node),
                                {static_cast<std::uint32_t>(r.end.line), static_cast<std::uint32_t>(r.end.column)}});
      }
    }
  }

  /// The optional top-level table `key`: nullptr where it is absent (defaults hold) or, with an
  /// error "key: must be <what>", not a table.
  const toml::table* section(const toml::table& root, std::string_view key, std::string_view what) {
    const toml::node* n = root.get(key);
    if (!n) return nullptr;
    const toml::table* t = n->as_table();
    if (!t) error(where(*n), fmt::format("{}: must be {}", key, what));
    return t;
  }

  void interpolator(const toml::table& root, Machine& m) {
    const toml::table* t = section(root, "interpolator", "a table");
    if (!t) return;
    allow_keys(*t, "interpolator.",
               {"period", "servo_period", "lookahead", "acceleration_filter", "jerk_filter", "corner_angle",
                "in_position", "block_time"});
    auto& s = m.interpolator;
    s.period_s = number(*t, "period", "interpolator.", "s", Check::kPositive, false).value_or(s.period_s);
    s.servo_period_s =
        number(*t, "servo_period", "interpolator.", "s", Check::kPositive, false).value_or(s.servo_period_s);
    const double ratio = s.period_s / s.servo_period_s;
    if (ratio < 1 - 1e-9 || std::fabs(ratio - std::round(ratio)) > 1e-6) {
      error(where(*t), fmt::format("interpolator: period {} s must be a whole multiple of "
                                   "servo_period {} s",
                                   s.period_s, s.servo_period_s));
    }
    for (auto [key, value] :
         {std::pair{"acceleration_filter", &s.acceleration_filter_s}, std::pair{"jerk_filter", &s.jerk_filter_s}}) {
      const auto v = number(*t, key, "interpolator.", "s", Check::kPositive, false);
      if (!v) continue;
      const double periods = *v / s.period_s;
      if (periods < 1 - 1e-9 || periods > 1000 || std::fabs(periods - std::round(periods)) > 1e-6) {
        error(where(*t->get(key)), fmt::format("interpolator.{}: {} s must be 1 to 1000 whole "
                                               "periods of {} s",
                                               key, *v, s.period_s));
      } else {
        *value = std::round(periods) * s.period_s;
      }
    }
    if (const auto v = number(*t, "corner_angle", "interpolator.", "deg", Check::kPositive, false)) {
      if (*v > 180) {
        error(where(*t->get("corner_angle")), fmt::format("interpolator.corner_angle: {} deg must be at most 180", *v));
      } else {
        s.corner_angle_rad = *v * units::kRadPerDeg;
      }
    }
    if (const auto v = number(*t, "in_position", "interpolator.", "mm | deg", Check::kPositive, false)) {
      s.in_position_mm = *v;
      s.in_position_rad = *v * units::kRadPerDeg;
    }
    if (const auto v = number(*t, "block_time", "interpolator.", "s", Check::kNonNegative, false)) {
      if (*v > 1) {
        error(where(*t->get("block_time")), fmt::format("interpolator.block_time: {} s is beyond any controller "
                                                        "(at most 1 s)",
                                                        *v));
      } else {
        s.block_time_s = *v;
      }
    }
    if (const toml::node* la = t->get("lookahead")) {
      // is_integer() first: toml++'s float-to-integer conversion overflows on huge floats.
      const auto v = la->is_integer() ? la->value<std::int64_t>() : std::nullopt;
      if (!v || *v < 1 || *v > 100000) {
        error(where(*la), fmt::format("interpolator.lookahead: must be a whole number of blocks "
                                      "from 1 to 100000, got {}",
                                      describe(*la)));
      } else {
        s.lookahead_blocks = static_cast<int>(*v);
      }
    }
  }

  /// `[dialect]`: `rtcp_on = ["M128"]`, `rtcp_off = ["M129"]`. The standard's M codes (M0-M9,
  /// M30, M48, M49, M60, M98, M99) keep their meaning and cannot be mapped; a code in both lists
  /// is an error.
  void dialect(const toml::table& root, Machine& m) {
    const toml::table* t = section(root, "dialect", "a table");
    if (!t) return;
    allow_keys(*t, "dialect.", {"rtcp_on", "rtcp_off"});
    for (auto [key, codes] : {std::pair{"rtcp_on", &m.dialect.rtcp_on}, std::pair{"rtcp_off", &m.dialect.rtcp_off}}) {
      const toml::node* list = t->get(key);
      if (!list) continue;
      const toml::array* a = list->as_array();
      if (!a) {
        error(where(*list),
              fmt::format("dialect.{}: must be a list of M codes (\"M128\"), got {}", key, describe(*list)));
        continue;
      }
      for (const toml::node& item : *a) {
        const auto text = item.value<std::string>();
        int code = -1;
        if (text && text->size() > 1 && (text->front() == 'M' || text->front() == 'm') &&
            text->find_first_not_of("0123456789", 1) == std::string::npos && text->size() <= 6) {
          code = std::stoi(text->substr(1));
        }
        if (code < 0) {
          error(where(item), fmt::format("dialect.{}: {} is not an M code such as \"M128\"", key, describe(item)));
        } else if (code <= 9 || code == 30 || code == 48 || code == 49 || code == 60 || code == 98 || code == 99) {
          error(where(item), fmt::format("dialect.{}: M{} is a standard code and keeps its meaning", key, code));
        } else {
          codes->push_back(code);
        }
      }
    }
    for (const int on : m.dialect.rtcp_on) {
      if (std::find(m.dialect.rtcp_off.begin(), m.dialect.rtcp_off.end(), on) != m.dialect.rtcp_off.end()) {
        error(where(*t), fmt::format("dialect: M{} is in both rtcp_on and rtcp_off", on));
      }
    }
  }

  /// `[tools]`: `T1 = { length = 100.0 }` per tool [mm], the machine's tool table.
  void tools(const toml::table& root, Machine& m) {
    const toml::table* t = section(root, "tools", "a table of tools (T1 = { length = 100.0 })");
    if (!t) return;
    for (const auto& [key, node] : *t) {
      const std::string name(key.str());
      const bool numbered = name.size() > 1 && name.size() <= 6 && name[0] == 'T' &&
                            name.find_first_not_of("0123456789", 1) == std::string::npos;
      const int tool_number = numbered ? std::stoi(name.substr(1)) : 0;
      const toml::table* tool = node.as_table();
      if (tool_number <= 0) {
        error(where(node), fmt::format("tools.{}: not a tool number such as T1", name));
      } else if (!tool) {
        error(where(node),
              fmt::format("tools.{}: must be a table (T1 = {{ length = 100.0 }}), got {}", name, describe(node)));
      } else {
        const std::string prefix = fmt::format("tools.{}.", name);
        allow_keys(*tool, prefix, {"length"});
        if (const auto length = number(*tool, "length", prefix, "mm", Check::kNonNegative))
          m.tools.push_back({tool_number, *length});
      }
    }
    // toml++ keeps keys in name order (T10 before T2); the table reads by number.
    std::ranges::sort(m.tools, {}, &MachineTool::number);
  }

  const std::string& file_;
  Diagnostics& d_;
};

}  // namespace

std::optional<std::string> Machine::limit_violation(const JointVector& q) const {
  for (int i = 0; i < kAxisCount; ++i) {
    if (!has_axis[i] || limits[i].continuous) continue;
    const double tol = 1e-9;  // [mm | rad]: round-off at a limit is not a violation
    if (q[i] < limits[i].min - tol || q[i] > limits[i].max + tol) {
      const double s = is_rotary(i) ? units::kDegPerRad : 1.0;
      const char* u = is_rotary(i) ? "deg" : "mm";
      return fmt::format("{} {:.4f} {} is outside its limits {:.4f} .. {:.4f} {}", kAxisLetters[i], q[i] * s, u,
                         limits[i].min * s, limits[i].max * s, u);
    }
  }
  return std::nullopt;
}

MachineResult parse_machine(const std::string& file, const std::string& text) {
  MachineResult r;
  Diagnostics d(file);
  try {
    const toml::table root = toml::parse(text, file);
    r.machine = Reader(file, d).read(root);
  } catch (const toml::parse_error& e) {
    d.error({static_cast<std::uint32_t>(e.source().begin.line), static_cast<std::uint32_t>(e.source().begin.column)},
            std::string(e.description()));
  }
  r.diagnostics = d.items();
  if (d.has_errors()) r.machine.reset();
  return r;
}

namespace {
std::string shipped_machine_names() {
  std::string names;
  for (const auto& [name, text] : builtin_machines()) names += (names.empty() ? "" : ", ") + name;
  return names;
}
}  // namespace

MachineResult load_machine(const std::string& path_or_name) {
  for (const auto& [name, text] : builtin_machines()) {
    if (name == path_or_name) return parse_machine("<built-in " + name + ">", text);
  }
  auto text = read_file(path_or_name);
  if (!text) {
    // A bare word that names no file was meant as a shipped machine's name.
    const bool bare_name = path_or_name.find('/') == std::string::npos && !path_or_name.ends_with(".toml") &&
                           !std::filesystem::exists(path_or_name);
    const std::string message = bare_name
                                    ? fmt::format(
                                          "no shipped machine is named '{}' and no file has that name; the shipped "
                                          "machines are {} ('ndcomp machine list')",
                                          path_or_name, shipped_machine_names())
                                    : text.failure().diagnostic().message;
    MachineResult r;
    r.diagnostics.push_back({Severity::kError, path_or_name, {}, message});
    return r;
  }
  return parse_machine(path_or_name, *text);
}

}  // namespace ndcomp::kin
