// `ndcomp testpiece`: the S-path and butterfly test programs of the paper.
#include <fmt/format.h>

#include <memory>

#include "cli_support.hpp"
#include "commands.hpp"
#include "ndcomp/core/files.hpp"
#include "ndcomp/testpiece/testpiece.hpp"

namespace ndcomp::cli {

Runner add_testpiece_command(CLI::App& app) {
  struct Options {
    std::string piece;
    std::string machine = kin::kDefaultMachine;
    std::string output;
    testpiece::ProgramOptions program;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("testpiece", "Write the NC program of a test piece: the "
                                                  "S-path or the butterfly of the paper");
  cmd->add_option("piece", o->piece, "s-path or butterfly")
      ->required()
      ->check(CLI::IsMember({"s-path", "butterfly"}));
  cmd->add_option("--machine,-m", o->machine, "Machine file, or a shipped machine's name")
      ->capture_default_str();
  cmd->add_flag("--rtcp", o->program.rtcp, "Tool-tip coordinates under G43.4 with G94 feed "
                                           "(default: axis coordinates with G93 inverse time)");
  cmd->add_option("--feed", o->program.feed_mm_per_min, "Tool tip feed [mm/min]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--chord-tolerance", o->program.chord_tolerance_mm,
                  "Largest deviation of the tool tip path from the chord between blocks [mm]")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str();
  cmd->add_option("-o,--output", o->output, "Output program ('-' for standard output)")->required();
  return [o]() {
    const auto machine = load_machine_or_report(o->machine);
    if (!machine) return kExitBadInput;
    o->program.tool_version = kVersion;
    const testpiece::TestPiece piece =
        o->piece == "s-path" ? testpiece::s_path() : testpiece::butterfly();
    const auto text = testpiece::program(piece, *machine, o->program);
    if (!text) {
      report(fmt::format("ndcomp testpiece: error: {}", text.error()));
      return kExitBadInput;
    }
    const auto written = write_file_atomically(o->output, *text, {.protected_inputs = {o->machine}});
    if (!written) {
      report(written.error());
      return kExitBadInput;
    }
    return kExitOk;
  };
}

}  // namespace ndcomp::cli
