#include "cli_support.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <iostream>

#include "ndcomp/core/files.hpp"
#include "ndcomp/core/progress.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/parser/tool_table.hpp"

namespace ndcomp::cli {

void ReadOptions::add_to(CLI::App& app) {
  app.add_flag("--integer-units", integer_units,
               "Integer coordinates (no decimal point) are least increments of 0.001 mm / "
               "0.0001 in / 0.001 deg, as on controllers set so");
  app.add_flag("--no-block-delete", no_block_delete, "Execute '/' blocks (block-delete switch off)");
  app.add_flag("--g98-at-start", g98_at_start,
               "Canned cycles return to the starting height (G98) until G99, as Fanuc and HNC-8 controllers start; "
               "default: to R (G99) until G98, as LinuxCNC");
  app.add_option("--arc-tolerance", arc_tolerance_mm,
                 "Allowed difference of an arc's end and start radius [mm] (also 0.1 % of the "
                 "radius); default 0.0283 mm in G21 and 0.00283 in in G20, as LinuxCNC")
      ->check(checked_by(&nc::ResolveOptions::arc_radius_tolerance_mm));
  app.add_option("--max-errors", max_errors, "Stop after this many errors")
      ->check(checked_by(&nc::ResolveOptions::max_errors));
  app.add_option("--subroutine-path", subroutine_path,
                 "Folders (':' between them) where `o<name> call` finds name.ngc when the program does not "
                 "define it, in order, then the program's own folder (LinuxCNC's SUBROUTINE_PATH)");
  app.add_option("--tools", tools,
                 "Tool table in LinuxCNC's format (T1 P1 Z100 ...; lengths in mm), in place of the machine file's "
                 "[tools]: the length of the tool T.. M6 puts in the spindle and of G43 H.., which prediction, "
                 "estimation and compensation use")
      ->check(CLI::ExistingFile);
  app.add_option("--max-moves", max_moves,
                 "Refuse a program that expands to more moves than this (subprogram repeats, canned-cycle pecks)")
      ->check(checked_by(&nc::ResolveOptions::max_moves))
      ->capture_default_str();
}

Expected<nc::ResolveOptions> ReadOptions::resolve_options() const {
  nc::ResolveOptions o;
  o.integer_unit = integer_units ? 0.001 : 1.0;
  o.block_delete = !no_block_delete;
  o.g99_at_start = !g98_at_start;
  if (arc_tolerance_mm) {
    o.arc_radius_tolerance_mm = *arc_tolerance_mm;
    o.arc_radius_tolerance_inch = *arc_tolerance_mm / units::kMmPerInch;
  }
  o.max_errors = max_errors;
  o.max_moves = max_moves;
  o.kinematic_codes = kinematic_codes;
  for (std::size_t from = 0; !subroutine_path.empty();) {
    const std::size_t colon = subroutine_path.find(':', from);
    const std::string dir = subroutine_path.substr(from, colon == std::string::npos ? colon : colon - from);
    if (!dir.empty()) o.subroutine_path.push_back(dir);
    if (colon == std::string::npos) break;
    from = colon + 1;
  }
  o.tool_table = machine_tools;
  o.tool_offset_sign = tool_offset_sign;
  if (!tools.empty()) {
    const auto text = read_file(tools);
    if (!text) return text.failure();
    auto table = nc::read_tool_table(tools, *text);
    if (!table) return table.failure();
    o.tool_table = std::move(*table);
  }
  return o;
}

void ReadOptions::use_machine(const kin::Machine& m) {
  kinematic_codes = nc::kLinuxCncKinematicCodes;
  for (const int code : m.dialect.rtcp_on) kinematic_codes.push_back({code, true});
  for (const int code : m.dialect.rtcp_off) kinematic_codes.push_back({code, false});
  tool_offset_sign = m.z_away_sign;
  machine_tools.clear();
  for (const kin::MachineTool& t : m.tools) machine_tools.push_back({t.number, t.length_mm});
}

void report(const std::string& message) { std::cerr << message << '\n'; }

bool distinct_outputs(const std::string& command, const std::vector<NamedOutput>& outputs) {
  namespace fs = std::filesystem;
  auto same = [](const std::string& a, const std::string& b) {
    if (a == "-" || b == "-") return a == b;
    std::error_code ec, ed;
    const fs::path x = fs::weakly_canonical(fs::absolute(a), ec), y = fs::weakly_canonical(fs::absolute(b), ed);
    return ec || ed ? a == b : x == y;
  };
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    for (std::size_t j = i + 1; j < outputs.size(); ++j) {
      if (outputs[i].path.empty() || outputs[j].path.empty() || !same(outputs[i].path, outputs[j].path)) continue;
      report(fmt::format("ndcomp {}: error: {} and {} name the same file {}; give each output its own", command,
                         outputs[i].option, outputs[j].option, outputs[j].path));
      return false;
    }
  }
  return true;
}

CLI::Option* add_columns_option(CLI::App& cmd, kin::TraceColumns& columns) {
  return cmd.add_option_function<std::string>(
      "--columns",
      [&columns](const std::string& spec) {
        auto parsed = kin::parse_trace_columns(spec);
        if (!parsed) throw CLI::ValidationError(parsed.error());
        columns = std::move(*parsed);
      },
      "Where the log's columns are, when it does not name them as a trace does: TRACE=[-]SOURCE[:UNIT][*FACTOR], "
      "comma separated; SOURCE a header name or, in a file of numbers alone (halsampler), $N, the N-th cell ($0: "
      "the row's index); UNIT s ms us, mm um m in, deg rad (README, \"Logs from real controllers\")");
}

Expected<kin::Trace> read_log(const std::string& file, const kin::TraceRequirements& needs,
                              const kin::TraceColumns& columns) {
  const auto text = read_file(file);
  if (!text) return text.failure();
  return kin::read_trace(file, *text, needs, columns);
}

std::optional<est::DesignCurve> load_design_curve(const std::string& file) {
  const auto text = read_file(file);
  if (!text) {
    report(text.error());
    return std::nullopt;
  }
  auto curve = est::read_design_curve(file, *text);
  if (!curve) {
    report(curve.error());
    return std::nullopt;
  }
  return std::move(*curve);
}

std::optional<kin::Machine> load_machine_or_report(const std::string& path_or_name) {
  kin::MachineResult r = kin::load_machine(path_or_name);
  for (const auto& d : r.diagnostics) report(d.format());
  return std::move(r.machine);
}

std::optional<LoadedProgram> load_program(const std::string& path, const ReadOptions& options,
                                          std::vector<Diagnostic>* collected, bool quiet, bool straight_code) {
  auto note = [&](const Diagnostic& d) {
    report(d.format());
    if (collected) collected->push_back(d);
  };
  auto text = read_file(path);
  if (!text) {
    report(text.error());
    if (collected) collected->push_back({Severity::kError, path, {}, text.failure().diagnostic().message});
    return std::nullopt;
  }
  const std::string name = path == "-" ? "<stdin>" : path;
  nc::ParseOptions po;
  po.max_errors = options.max_errors;
  nc::ParseResult parsed;
  {
    Progress bar("parsing " + name, quiet);  // erased before the diagnostics are printed
    po.progress = [&](std::size_t done, std::size_t total) { bar.update(done >> 20, total >> 20, "MiB"); };
    parsed = nc::parse(name, std::move(*text), po);
  }
  for (const auto& d : parsed.diagnostics) note(d);
  if (!parsed.ok()) return std::nullopt;
  nc::ResolveResult resolved;
  {
    Progress bar("resolving " + name, quiet);
    auto options_or = options.resolve_options();
    if (!options_or) {
      report(options_or.error());
      return std::nullopt;
    }
    nc::ResolveOptions ro = std::move(*options_or);
    ro.progress = [&](std::size_t done, std::size_t total) { bar.update(done, total, "blocks"); };
    ro.straight_code = straight_code;
    resolved = nc::resolve(parsed.program, ro);
  }
  for (const auto& d : resolved.diagnostics) note(d);
  if (!resolved.ok()) return std::nullopt;
  return LoadedProgram{std::move(parsed.program), std::move(resolved.toolpath), std::move(resolved.straight_code)};
}

std::optional<OutputWithSummary> open_outputs(const std::string& output, const std::string& summary_path,
                                              const std::vector<std::string>& protected_inputs) {
  auto main = OutputFile::open(output, {.protected_inputs = protected_inputs});
  if (!main) {
    report(main.error());
    return std::nullopt;
  }
  OutputWithSummary files{std::move(*main), std::nullopt};
  if (summary_path.empty()) return files;
  auto summary = OutputFile::open(summary_path, {.protected_inputs = protected_inputs});
  if (!summary) {
    report(summary.error());
    return std::nullopt;
  }
  files.summary.emplace(std::move(*summary));
  return files;
}

Expected<void> OutputWithSummary::commit(std::string_view summary_text) {
  if (summary) {
    if (auto w = summary->write(summary_text); !w) return w;
  }
  if (auto c = main.commit(); !c) return c;
  return summary ? summary->commit() : Expected<void>{};
}

void add_json_flag(CLI::App& cmd, bool& json, const std::string& output) {
  cmd.add_flag("--json", json,
               "Print the summary JSON (as --summary writes it; schema in the README) on standard "
               "output instead of the table");
  cmd.parse_complete_callback([&json, &output] {
    if (json && output == "-") {
      throw CLI::ValidationError("--json", "prints on standard output; write the output to a file, not '-'");
    }
  });
}

}  // namespace ndcomp::cli
