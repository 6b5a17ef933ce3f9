#pragma once
// Shared pieces of the ndcomp subcommands: loading a program with its diagnostics, options
// common to every command that reads NC text, exit codes.

#include <CLI/CLI.hpp>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "ndcomp/core/files.hpp"
#include "ndcomp/estimator/design_curve.hpp"
#include "ndcomp/kinematics/machine.hpp"
#include "ndcomp/kinematics/trace.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/resolve.hpp"

namespace ndcomp::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitBadInput = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitInternal = 3;

#ifndef NDCOMP_VERSION
#define NDCOMP_VERSION "unknown"
#endif
inline constexpr const char* kVersion = NDCOMP_VERSION;

/// Options of every command that reads NC programs.
struct ReadOptions {
  bool integer_units = false;
  bool no_block_delete = false;
  bool g98_at_start = false;
  std::optional<double> arc_tolerance_mm;  ///< replaces the G21 and G20 defaults
  std::size_t max_errors = 20;
  std::size_t max_moves = nc::ResolveOptions{}.max_moves;
  std::string subroutine_path;  ///< folders separated by ':'
  std::string tools;            ///< LinuxCNC tool table file, lengths in mm (--tools)

  /// The machine's own kinematic M codes (its `[dialect]` table), after LinuxCNC's.
  std::vector<nc::KinematicCode> kinematic_codes = nc::kLinuxCncKinematicCodes;
  /// The machine's tool table (its `[tools]`), where no --tools file replaces it.
  std::vector<nc::ToolEntry> machine_tools;
  double tool_offset_sign = 1;  ///< the machine's Machine::z_away_sign

  void add_to(CLI::App& app);
  /// Reads programs for machine m from now on: in its dialect, with its tool table.
  void use_machine(const kin::Machine& m);
  /// The resolver's options, the tool table read (an error names the file and line).
  [[nodiscard]] Expected<nc::ResolveOptions> resolve_options() const;
};

/// A CLI check of one field of a library options struct by the struct's own `invalid()`, so
/// that its bounds are written once: the value (times `to_field`, a unit conversion) set on
/// default options; the struct's sentence is the error.
template <class Options, class T>
CLI::Validator checked_by(T Options::*field, double to_field = 1) {
  return CLI::Validator(
      [field, to_field](std::string& text) -> std::string {
        double value = 0;
        if (!CLI::detail::lexical_cast(text, value)) return "not a number: " + text;
        value *= to_field;
        if constexpr (std::is_integral_v<T>) {  // a count: whole, and within its type
          if (value != std::floor(value)) return "not a whole number: " + text;
          if (value < static_cast<double>(std::numeric_limits<T>::min()) ||
              value > static_cast<double>(std::numeric_limits<T>::max())) {
            return text + " is out of range";
          }
        }
        Options o;
        o.*field = static_cast<T>(value);
        const std::optional<std::string> why = o.invalid();
        return why ? *why : std::string();
      },
      "");
}

/// Adds `--columns SPEC` to a command that reads traces or logs: where their columns are when
/// the file does not name them as a trace does (a controller's export, halsampler's output).
CLI::Option* add_columns_option(CLI::App& cmd, kin::TraceColumns& columns);

/// Reads the trace or log `file` (its columns found by `columns`).
Expected<kin::Trace> read_log(const std::string& file, const kin::TraceRequirements& needs,
                              const kin::TraceColumns& columns);

/// The design curve of `--ideal FILE`, or nullopt after printing why.
std::optional<est::DesignCurve> load_design_curve(const std::string& file);

struct LoadedProgram {
  nc::Program program;
  nc::Toolpath toolpath;
  nc::StraightCode straight;  ///< the program as it ran, where load_program was asked for it
};

/// Reads, parses and resolves `path`, printing every diagnostic to stderr (and appending it to
/// `collected` when given); nullopt when there was an error (the diagnostics say which). A long
/// file shows a progress bar on a terminal unless `quiet`. `straight_code`: also write the
/// program as it ran (nc::ResolveOptions::straight_code).
std::optional<LoadedProgram> load_program(const std::string& path, const ReadOptions& options,
                                          std::vector<Diagnostic>* collected = nullptr, bool quiet = false,
                                          bool straight_code = false);

/// Reads a machine file or shipped machine, printing its diagnostics; nullopt on error.
std::optional<kin::Machine> load_machine_or_report(const std::string& path_or_name);

/// A command's main output and its summary JSON (`--summary`, empty: none), opened before the
/// work, so that an output that cannot be written is told at once, not after a long run; both
/// files appear only once both are complete.
struct OutputWithSummary {
  OutputFile main;
  std::optional<OutputFile> summary;
  /// Writes the summary and commits both.
  Expected<void> commit(std::string_view summary_text);
};
/// Opens both (printing the error, and nullopt, where one cannot be).
std::optional<OutputWithSummary> open_outputs(const std::string& output, const std::string& summary_path,
                                              const std::vector<std::string>& protected_inputs);

/// Adds `--json` to a command whose `-o` file is its main output: the summary JSON on standard
/// output in place of the table; refused (usage error) with `-o -`, which takes standard output.
void add_json_flag(CLI::App& cmd, bool& json, const std::string& output);

/// One output of a command named by its option, and its path (empty: not asked for).
struct NamedOutput {
  std::string option, path;
};
/// Refuses two outputs of one command on one file (the last rename would win): prints which and
/// returns false (a usage error).
bool distinct_outputs(const std::string& command, const std::vector<NamedOutput>& outputs);

/// Prints `message` (already `file: error: ...` formatted) to stderr.
void report(const std::string& message);

}  // namespace ndcomp::cli
