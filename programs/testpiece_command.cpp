// `ndcomp testpiece`: the S-path and butterfly test programs of the paper, and a machine's identification program.
#include <fmt/format.h>

#include <cmath>
#include <memory>

#include "cli_support.hpp"
#include "commands.hpp"
#include "ndcomp/core/files.hpp"
#include "ndcomp/estimator/design_curve.hpp"
#include "ndcomp/parser/resolve.hpp"
#include "ndcomp/predictor/simulate.hpp"
#include "ndcomp/testpiece/testpiece.hpp"

namespace ndcomp::cli {
namespace {
constexpr double kDesignChordMm = 1e-5;  // the design curve 100 times finer than the default program

/// The excitation program of as many cycles as take `duration_s` of motion at least, one cycle's
/// time predicted on the machine (its in-position waits and servo lag make it half as long again
/// as the moves' own times).
Expected<std::string> excitation_program(const kin::Machine& m, double duration_s, testpiece::ExcitationOptions o) {
  o.cycles = 1;
  const auto one = testpiece::excitation(m, o);
  if (!one) return one;
  const nc::ParseResult parsed = nc::parse("excitation", *one);
  const nc::ResolveResult resolved = nc::resolve(parsed.program);
  if (!parsed.ok() || !resolved.ok()) return Error{"the excitation program does not read back (a defect of ndcomp)"};
  const auto summary = pred::simulate(parsed.program, resolved.toolpath, m, [](const kin::TraceSample&) {});
  if (!summary) return summary.failure();
  o.cycle_s = summary->duration_s;
  o.cycles = std::max(1, static_cast<int>(std::ceil(duration_s / o.cycle_s)));
  return testpiece::excitation(m, o);
}

}  // namespace

Runner add_testpiece_command(CLI::App& app) {
  struct Options {
    std::string piece;
    std::string machine = kin::kDefaultMachine;
    std::string output;
    std::string ideal;
    testpiece::ProgramOptions program;
    testpiece::ExcitationOptions excitation;
    double duration_s = 60;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("testpiece",
                                     "Write the NC program of a test piece: the "
                                     "S-path or the butterfly of the paper, or a machine's "
                                     "identification program");
  cmd->add_option("piece", o->piece,
                  "s-path, butterfly, or excitation (every axis of the machine back and forth at "
                  "three speeds within its limits, for identify)")
      ->required()
      ->check(CLI::IsMember({"s-path", "butterfly", "excitation"}));
  cmd->add_option("--duration", o->duration_s, "excitation: motion time on the machine's model, at least [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--machine,-m", o->machine, "Machine file, or a shipped machine's name")->capture_default_str();
  cmd->add_flag("--rtcp", o->program.rtcp,
                "Tool-tip coordinates under G43.4 with G94 feed "
                "(default: axis coordinates with G93 inverse time)");
  cmd->add_option("--feed", o->program.feed_mm_per_min, "Tool tip feed [mm/min]")
      ->check(checked_by(&testpiece::ProgramOptions::feed_mm_per_min))
      ->capture_default_str();
  cmd->add_option("--chord-tolerance", o->program.chord_tolerance_mm,
                  "Largest deviation of the tool tip path from the chord between blocks [mm]")
      ->check(checked_by(&testpiece::ProgramOptions::chord_tolerance_mm))
      ->capture_default_str();
  cmd->add_option("-o,--output", o->output, "Output program ('-' for standard output)")->required();
  cmd->add_option("--write-ideal", o->ideal,
                  "Also write the piece's design as a curve CSV for --ideal: the plunge, the curve within 0.00001 mm "
                  "and the retract (x y z tool tip, i j k tool axis, workpiece frame)");
  return [o]() {
    const auto machine = load_machine_or_report(o->machine);
    if (!machine) return kExitBadInput;
    o->program.tool_version = o->excitation.tool_version = kVersion;
    const testpiece::TestPiece piece = o->piece == "s-path" ? testpiece::s_path() : testpiece::butterfly();
    const auto text = o->piece == "excitation" ? excitation_program(*machine, o->duration_s, o->excitation)
                                               : testpiece::program(piece, *machine, o->program);
    if (!text) {
      report(fmt::format("ndcomp testpiece: error: {}", text.error()));
      return kExitBadInput;
    }
    if (!distinct_outputs("testpiece", {{"-o", o->output}, {"--write-ideal", o->ideal}})) return kExitUsage;
    // Both files appear together, only once both are complete.
    auto out = open_outputs(o->output, o->ideal, {o->machine});
    if (!out) return kExitBadInput;
    if (o->piece == "excitation" && !o->ideal.empty()) {
      report("ndcomp testpiece: error: --write-ideal is for s-path and butterfly: an excitation program has no design");
      return kExitUsage;
    }
    std::string curve;
    if (!o->ideal.empty()) {
      std::vector<est::Vec3> tips, axes;
      for (const kin::ToolPose& p : testpiece::design_path(piece, o->program.clearance_mm, kDesignChordMm)) {
        tips.push_back(p.tip);
        axes.push_back(p.axis);
      }
      curve = est::design_curve_csv(tips, axes);
    }
    Expected<void> written = out->main.write(*text);
    if (written) written = out->commit(curve);
    if (!written) {
      report(written.error());
      return kExitBadInput;
    }
    return kExitOk;
  };
}

}  // namespace ndcomp::cli
