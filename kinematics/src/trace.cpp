#include "ndcomp/kinematics/trace.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "ndcomp/core/csv.hpp"
#include "ndcomp/core/memory.hpp"
#include "ndcomp/core/text.hpp"
#include "ndcomp/core/units.hpp"

namespace ndcomp::kin {
TraceWriter::TraceWriter(const Machine& m) {
  axes_ = m.has_axis;
  out_ = "t,block,rapid";
  for (const char* kind : {"_cmd", "_act"}) {
    for (int k = 0; k < kAxisCount; ++k) {
      if (axes_[k]) append_format(out_, ",{}{}", kAxisLetters[k], kind);
    }
  }
  for (const char* kind : {"_cmd", "_act"}) {
    for (const char* c : {"x", "y", "z", "i", "j", "k"}) append_format(out_, ",{}{}", c, kind);
  }
  out_ += '\n';
}

void TraceWriter::add(const TraceSample& s) {
  if (out_.capacity() - out_.size() < 4096) reserve_huge(out_, 2 * out_.capacity() + (std::size_t{1} << 21));
  // 1 nm and 1e-8 deg: far below any error of interest, and stable across platforms.
  append_fixed(out_, s.t, 4);
  append_format(out_, ",{},{}", s.line, s.rapid ? 1 : 0);
  for (const JointVector* q : {&s.command, &s.actual}) {
    for (int k = 0; k < kAxisCount; ++k) {
      if (!axes_[k]) continue;
      out_ += ',';
      if (is_rotary(k))
        append_fixed(out_, units::rad_to_deg((*q)[k]), 8);
      else
        append_fixed(out_, (*q)[k], 6);
    }
  }
  for (const ToolPose* p : {&s.command_pose, &s.actual_pose}) {
    for (int c = 0; c < 3; ++c) {
      out_ += ',';
      append_fixed(out_, p->tip[c], 6);
    }
    for (int c = 0; c < 3; ++c) {
      out_ += ',';
      append_fixed(out_, p->axis[c], 9);
    }
  }
  out_ += '\n';
}

namespace {

/// A tool axis whose length is off 1 by more than this is an error (the writer's 9 decimals
/// leave 1e-9; a log that is not normalised, or holds angles, is far off).
constexpr double kUnitTolerance = 1e-4;

/// Where one trace column is read from: a column of the table (or the row's index) and the scale
/// to internal units.
struct ColumnRead {
  std::optional<std::size_t> column;  ///< nullopt: the row's index ($0)
  double scale = 1;
};

/// The columns of a table a trace reads, by the column map or by their own names.
class ColumnLookup {
 public:
  ColumnLookup(const CsvTable& table, const TraceColumns& map, std::string file)
      : table_(table), map_(map), file_(std::move(file)) {}

  /// Trace column `name`, whose own unit is `native_scale` per internal unit; nullopt where the
  /// file lacks it (then, if `needed`, it is listed as missing).
  std::optional<ColumnRead> find(const std::string& name, double native_scale, bool needed) {
    if (const ColumnSource* s = map_.find(name)) {
      if (s->column == "$0") return ColumnRead{std::nullopt, s->scale};
      if (const auto c = table_.column(s->column)) return ColumnRead{*c, s->scale};
      unmapped_.push_back(fmt::format("{}={}", name, s->column));
      return std::nullopt;
    }
    if (const auto c = table_.column(name)) return ColumnRead{*c, native_scale};
    if (needed) missing_.push_back(name);
    return std::nullopt;
  }

  /// Why the columns found do not do, if they do not.
  [[nodiscard]] std::optional<std::string> problem() const {
    if (!unmapped_.empty()) {
      const bool headerless = map_.headerless();
      constexpr std::size_t kShown = 20;  // of a wide header's names
      const std::vector<std::string> shown(table_.columns.begin(),
                                           table_.columns.begin() + std::min(kShown, table_.columns.size()));
      return fmt::format("{}:1:1: error: --columns {}: {}", file_, fmt::join(unmapped_, " "),
                         headerless ? fmt::format("the rows have {} cells", table_.columns.size())
                                    : fmt::format("no such column in the header ({}{})", fmt::join(shown, ", "),
                                                  table_.columns.size() > shown.size() ? ", ..." : ""));
    }
    if (missing_.empty()) return std::nullopt;
    return fmt::format(
        "{}:1:1: error: missing column{} {} (a trace needs t and, for every axis used, <AXIS>_cmd and "
        "<AXIS>_act{})",
        file_, missing_.size() == 1 ? "" : "s", fmt::join(missing_, ", "),
        map_.sources.empty() ? "" : "; --columns maps the others");
  }

 private:
  const CsvTable& table_;
  const TraceColumns& map_;
  std::string file_;
  std::vector<std::string> unmapped_, missing_;
};

}  // namespace

Expected<Trace> read_trace(const std::string& file, std::string_view text, const TraceRequirements& needs,
                           const TraceColumns& columns) {
  CsvResult csv = parse_csv(file, text, {.separator = Separator::detect, .header = !columns.headerless()});
  if (!csv.table) return Error{format_all(csv.diagnostics)};
  const CsvTable& table = *csv.table;
  Trace trace;
  trace.file = file;
  // Which columns are needed, and which were found.
  ColumnLookup lookup(table, columns, file);
  const auto t = lookup.find("t", 1, true);
  std::array<std::optional<ColumnRead>, kAxisCount> cmd, act;
  for (int k = 0; k < kAxisCount; ++k) {
    const double scale = is_rotary(k) ? units::kRadPerDeg : 1.0;  // deg in the file
    cmd[k] = lookup.find(fmt::format("{}_cmd", kAxisLetters[k]), scale, needs.axes[k]);
    act[k] = lookup.find(fmt::format("{}_act", kAxisLetters[k]), scale, needs.axes[k]);
  }
  static constexpr std::array<const char*, 6> kTip{"x", "y", "z", "i", "j", "k"};
  std::array<std::optional<ColumnRead>, 6> tip_cmd, tip_act;
  for (std::size_t c = 0; c < kTip.size(); ++c) {
    tip_cmd[c] = lookup.find(fmt::format("{}_cmd", kTip[c]), 1, false);
    tip_act[c] = lookup.find(fmt::format("{}_act", kTip[c]), 1, false);
  }
  const auto block = lookup.find("block", 1, false), rapid = lookup.find("rapid", 1, false);
  if (const auto why = lookup.problem()) return Error{*why};
  const std::size_t n = table.rows();
  if (n < needs.min_rows) {
    return Error::at(file, {},
                     fmt::format("{} row{} of samples, at least {} needed", n, n == 1 ? "" : "s", needs.min_rows));
  }
  // A cell of a column that is read must be a number.
  auto read_column = [&](const std::optional<ColumnRead>& c, std::vector<double>& out) -> Expected<void> {
    if (!c) return {};
    reserve_huge(out, n);
    for (std::size_t r = 0; r < n; ++r) {
      if (!c->column) {
        out.push_back(static_cast<double>(r) * c->scale);
        continue;
      }
      const double v = table.at(r, *c->column);
      if (std::isnan(v)) {
        return Error::at(file, {table.lines[r], 0}, fmt::format("column {}: empty cell", table.columns[*c->column]));
      }
      out.push_back(v * c->scale);
    }
    return {};
  };
  if (auto r = read_column(t, trace.t); !r) return r.failure();
  for (std::size_t r = 1; r < n; ++r) {
    if (!(trace.t[r] > trace.t[r - 1])) {
      return Error::at(file, {table.lines[r], 0},
                       fmt::format("time {} s does not increase (previous row: {} s)", trace.t[r], trace.t[r - 1]));
    }
  }
  trace.rows = table.lines;
  if (block) {
    std::vector<double> blocks;
    if (auto r = read_column(block, blocks); !r) return r.failure();
    trace.block.reserve(n);
    for (double v : blocks) trace.block.push_back(v >= 0 && v < 4e9 ? static_cast<std::uint32_t>(v) : 0);
  }
  if (rapid) {
    std::vector<double> flags;
    if (auto r = read_column(rapid, flags); !r) return r.failure();
    trace.rapid.reserve(n);
    for (double v : flags) trace.rapid.push_back(v != 0 ? 1 : 0);
  }
  for (int k = 0; k < kAxisCount; ++k) {
    if (auto r = read_column(cmd[k], trace.command[k]); !r) return r.failure();
    if (auto r = read_column(act[k], trace.actual[k]); !r) return r.failure();
  }
  for (std::size_t c = 0; c < kTip.size(); ++c) {
    if (auto r = read_column(tip_cmd[c], trace.tip_command[c]); !r) return r.failure();
    if (auto r = read_column(tip_act[c], trace.tip_actual[c]); !r) return r.failure();
  }
  // The tool-tip columns come as a whole, and the tool axis is a unit vector.
  for (const auto* side : {&trace.tip_command, &trace.tip_actual}) {
    const char* suffix = side == &trace.tip_command ? "cmd" : "act";
    std::size_t present = 0;
    for (const auto& column : *side) present += column.empty() ? 0 : 1;
    if (present != 0 && present != side->size()) {
      return Error::at(file, {1, 1},
                       fmt::format("the tool-tip columns x_{0} y_{0} z_{0} i_{0} j_{0} k_{0} come together; {1} of "
                                   "the 6 are present",
                                   suffix, present));
    }
    if (present == 0) continue;
    for (std::size_t r = 0; r < n; ++r) {
      const double norm =
          std::sqrt(std::pow((*side)[3][r], 2) + std::pow((*side)[4][r], 2) + std::pow((*side)[5][r], 2));
      if (std::fabs(norm - 1) > kUnitTolerance) {
        return Error::at(file, {table.lines[r], 0},
                         fmt::format("the tool axis (i_{}, j_{}, k_{}) = ({}, {}, {}) is not a "
                                     "unit vector: its length is {:.6g}",
                                     suffix, suffix, suffix, (*side)[3][r], (*side)[4][r], (*side)[5][r], norm));
      }
    }
  }
  return trace;
}

std::vector<std::size_t> feed_rows(const Trace& trace, const std::vector<std::uint32_t>& rapid_lines) {
  std::vector<std::size_t> rows;
  for (std::size_t r = 0; r < trace.size(); ++r) {
    const bool rapid =
        !trace.rapid.empty()
            ? trace.rapid[r] != 0
            : !trace.block.empty() && std::binary_search(rapid_lines.begin(), rapid_lines.end(), trace.block[r]);
    const bool no_block = trace.rapid.empty() && !trace.block.empty() && trace.block[r] == 0;
    if (!rapid && !no_block) rows.push_back(r);
  }
  return rows;
}

Expected<TracePoses> trace_poses(const Trace& trace, const Machine& m, bool command) {
  const auto& tip = command ? trace.tip_command : trace.tip_actual;
  const auto& axes = command ? trace.command : trace.actual;
  const char* suffix = command ? "cmd" : "act";
  TracePoses p;
  p.tips.reserve(trace.size());
  p.axes.reserve(trace.size());
  if (!tip[0].empty()) {
    for (std::size_t r = 0; r < trace.size(); ++r) {
      p.tips.emplace_back(tip[0][r], tip[1][r], tip[2][r]);
      p.axes.push_back(Eigen::Vector3d(tip[3][r], tip[4][r], tip[5][r]).normalized());
    }
    return p;
  }
  std::string missing;
  for (int k = 0; k < kAxisCount; ++k) {
    if (m.has_axis[k] && axes[static_cast<std::size_t>(k)].empty())
      missing += fmt::format(" {}_{}", kAxisLetters[k], suffix);
  }
  if (!missing.empty()) {
    return Error::at(trace.file, {1, 1},
                     fmt::format("no tool-tip columns x_{0} .. k_{0}, and the axis columns of machine {1} are "
                                 "incomplete: missing{2}",
                                 suffix, m.name, missing));
  }
  for (std::size_t r = 0; r < trace.size(); ++r) {
    JointVector q = JointVector::Zero();
    for (int k = 0; k < kAxisCount; ++k) {
      if (m.has_axis[k]) q[k] = axes[k][r];
    }
    const ToolPose pose = forward(m, q);
    p.tips.push_back(pose.tip);
    p.axes.push_back(pose.axis);
  }
  return p;
}

}  // namespace ndcomp::kin
