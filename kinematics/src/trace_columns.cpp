#include "ndcomp/kinematics/trace_columns.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <optional>
#include <utility>

#include "ndcomp/core/units.hpp"
#include "ndcomp/kinematics/machine.hpp"

namespace ndcomp::kin {
namespace {

/// What a trace column holds, and so which units it can come in.
enum class Quantity { time, line, flag, length, angle, direction };

struct Unit {
  std::string_view name;
  Quantity quantity;
  double to_internal;
};
constexpr std::array<Unit, 9> kUnits{{
    {"s", Quantity::time, 1},
    {"ms", Quantity::time, 1e-3},
    {"us", Quantity::time, 1e-6},
    {"mm", Quantity::length, 1},
    {"um", Quantity::length, 1e-3},
    {"m", Quantity::length, 1e3},
    {"in", Quantity::length, units::kMmPerInch},
    {"deg", Quantity::angle, units::kRadPerDeg},
    {"rad", Quantity::angle, 1},
}};

/// The quantity of a trace column, nullopt for a name that is none.
std::optional<Quantity> quantity_of(std::string_view name) {
  if (name == "t") return Quantity::time;
  if (name == "block") return Quantity::line;
  if (name == "rapid") return Quantity::flag;
  if (name.size() != 5 || !(name.ends_with("_cmd") || name.ends_with("_act"))) return std::nullopt;
  const char c = name[0];
  if (const auto* axis = std::find(kAxisLetters.begin(), kAxisLetters.end(), c); axis != kAxisLetters.end()) {
    return is_rotary(static_cast<int>(axis - kAxisLetters.begin())) ? Quantity::angle : Quantity::length;
  }
  if (c == 'x' || c == 'y' || c == 'z') return Quantity::length;
  if (c == 'i' || c == 'j' || c == 'k') return Quantity::direction;
  return std::nullopt;
}

/// The trace's own unit of a quantity, in internal units per file unit.
double native_scale(Quantity q) { return q == Quantity::angle ? units::kRadPerDeg : 1; }

std::string units_of(Quantity q) {
  std::string names;
  for (const Unit& u : kUnits) {
    if (u.quantity == q) names += fmt::format("{}{}", names.empty() ? "" : " ", u.name);
  }
  return names;
}

std::string_view trimmed(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return s;
}

/// The entries of a spec, split at the commas outside double quotes.
std::vector<std::string_view> entries_of(std::string_view spec) {
  std::vector<std::string_view> entries;
  bool quoted = false;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= spec.size(); ++i) {
    if (i < spec.size() && spec[i] == '"') quoted = !quoted;
    if (i == spec.size() || (spec[i] == ',' && !quoted)) {
      entries.push_back(trimmed(spec.substr(start, i - start)));
      start = i + 1;
    }
  }
  return entries;
}

/// One entry `TRACE=[-]SOURCE[:UNIT][*FACTOR]` read into its trace column's name and source.
Expected<std::pair<std::string, ColumnSource>> entry_of(std::string_view entry) {
  auto fail = [&](const std::string& why) -> Error { return Error{fmt::format("--columns: \"{}\": {}", entry, why)}; };
  const std::size_t eq = entry.find('=');
  if (eq == std::string_view::npos) return fail("no '=': each entry is TRACE=SOURCE, e.g. X_act=$7");
  const std::string_view name = trimmed(entry.substr(0, eq));
  const auto quantity = quantity_of(name);
  if (!quantity) {
    return fail(fmt::format("\"{}\" is no trace column (t, block, rapid, X_cmd .. C_act, x_cmd .. k_act)", name));
  }
  std::string_view rest = trimmed(entry.substr(eq + 1));
  ColumnSource source;
  if (rest.starts_with('-')) {
    source.scale = -1;
    rest.remove_prefix(1);
  }
  // The file's column, quoted or up to the first ':' or '*'.
  if (rest.starts_with('"')) {
    const std::size_t close = rest.find('"', 1);
    if (close == std::string_view::npos) return fail("a quote that does not close");
    source.column = std::string(rest.substr(1, close - 1));
    rest.remove_prefix(close + 1);
  } else {
    const std::size_t end = std::min(rest.find(':'), rest.find('*'));
    source.column = std::string(trimmed(rest.substr(0, end)));
    rest.remove_prefix(std::min(end, rest.size()));
  }
  if (source.column.empty()) return fail("no source column");
  const bool numbered = source.column.front() == '$';
  if (numbered) {
    std::size_t n = 0;
    const auto* end = source.column.data() + source.column.size();
    const auto r = std::from_chars(source.column.data() + 1, end, n);
    if (r.ec != std::errc() || r.ptr != end)
      return fail(fmt::format("\"{}\" is no cell number ($1, $2, ...)", source.column));
    if (n == 0 && *quantity != Quantity::time) return fail("$0, the row's index, can only be the time");
  }
  // Its unit and factor, in either order.
  double unit = native_scale(*quantity);
  bool have_unit = false, have_factor = false;
  while (!rest.empty()) {
    const char kind = rest.front();
    rest.remove_prefix(1);
    const std::size_t end = std::min(rest.find(':'), rest.find('*'));
    const std::string_view value = trimmed(rest.substr(0, end));
    rest.remove_prefix(std::min(end, rest.size()));
    if (kind == ':' && !have_unit) {
      const auto* u = std::find_if(kUnits.begin(), kUnits.end(), [&](const Unit& x) { return x.name == value; });
      if (u == kUnits.end() || u->quantity != *quantity) {
        const std::string known = units_of(*quantity);
        return fail(known.empty() ? fmt::format("{} takes no unit", name)
                                  : fmt::format("\"{}\" is not a unit of {}: {}", value, name, known));
      }
      unit = u->to_internal;
      have_unit = true;
    } else if (kind == '*' && !have_factor) {
      double factor = 0;
      const auto r = std::from_chars(value.data(), value.data() + value.size(), factor);
      if (r.ec != std::errc() || r.ptr != value.data() + value.size() || !std::isfinite(factor) || factor == 0) {
        return fail(fmt::format("\"{}\" is not a finite factor other than 0", value));
      }
      source.scale *= factor;
      have_factor = true;
    } else {
      return fail(fmt::format("a second '{}': one unit (:UNIT) and one factor (*FACTOR) at most", kind));
    }
  }
  if ((*quantity == Quantity::line || *quantity == Quantity::flag) && (source.scale != 1 || have_unit)) {
    return fail(fmt::format("{} is read as it is: no sign, unit or factor", name));
  }
  source.scale *= unit;
  return std::pair{std::string(name), std::move(source)};
}

/// A cell number `$N` (N >= 1): the file has no header.
bool is_cell_number(const ColumnSource& s) { return s.column.front() == '$' && s.column != "$0"; }

}  // namespace

bool TraceColumns::headerless() const {
  return std::any_of(sources.begin(), sources.end(), [](const auto& s) { return is_cell_number(s.second); });
}

const ColumnSource* TraceColumns::find(std::string_view trace_column) const {
  const auto it = sources.find(trace_column);
  return it == sources.end() ? nullptr : &it->second;
}

Expected<TraceColumns> parse_trace_columns(std::string_view spec) {
  TraceColumns columns;
  std::size_t numbered = 0, named = 0;
  for (const std::string_view entry : entries_of(spec)) {
    if (entry.empty()) continue;
    auto e = entry_of(entry);
    if (!e) return e.failure();
    if (columns.sources.contains(e->first)) {
      return Error{fmt::format("--columns: {} is mapped twice", e->first)};
    }
    numbered += is_cell_number(e->second) ? 1 : 0;
    named += e->second.column.front() != '$' ? 1 : 0;
    columns.sources.emplace(std::move(e->first), std::move(e->second));
  }
  if (columns.sources.empty()) return Error{"--columns: no entry (TRACE=SOURCE, comma separated)"};
  if (numbered != 0 && named != 0) {
    return Error{
        "--columns: the sources are all cell numbers ($N, a file without a header) or all names of "
        "its header, not both"};
  }
  return columns;
}

}  // namespace ndcomp::kin
