// `ndcomp estimate`: the ND, classical and orientation errors of a trace against the ideal
// path (the trace's own command, or the original program's).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>

#include "cli_support.hpp"
#include "commands.hpp"
#include "ndcomp/compensator/measured.hpp"
#include "ndcomp/core/files.hpp"
#include "ndcomp/core/json_text.hpp"
#include "ndcomp/core/progress.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/estimator/estimate.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/kinematics/trace.hpp"
#include "ndcomp/predictor/path.hpp"

namespace ndcomp::cli {

Runner add_estimate_command(CLI::App& app) {
  struct Options {
    std::string trace;
    std::string program;
    std::string ideal;
    std::string machine = kin::kDefaultMachine;
    std::string output;
    std::string summary;
    std::string matching = "zone";
    bool final_only = false;
    double delta_max = 1e-4;
    bool quiet = false;
    bool json = false;
    kin::TraceColumns columns;
    ReadOptions read;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("estimate",
                                     "Measure the datum-free (ND) contouring error of a "
                                     "trace by minimum-zone registration, with the "
                                     "classical and orientation errors");
  cmd->add_option("trace", o->trace,
                  "Trace CSV: t and the tool-tip columns, or the axis columns "
                  "('-' for standard input)")
      ->required();
  add_columns_option(*cmd, o->columns);
  cmd->add_option("--program", o->program,
                  "Original NC program: its own geometry (lines and arcs as "
                  "the interpolator moves them) is the ideal path (default: "
                  "the trace's command)");
  cmd->add_option("--ideal", o->ideal,
                  "Design curve CSV (x, y, z [mm] of the tool tip in the workpiece frame, optionally i, j, k and "
                  "run): the ideal path instead of the program's geometry or the trace's command (--program then "
                  "only says which samples are rapids); without i, j, k the orientation error is against +z")
      ->check(CLI::ExistingFile);
  cmd->add_option("--machine,-m", o->machine,
                  "Machine file, or a shipped machine's name (for "
                  "--program and for traces without tool-tip columns)")
      ->capture_default_str();
  cmd->add_option("-o,--output", o->output, "Errors CSV ('-' for standard output)")->required();
  cmd->add_option("--summary", o->summary, "Summary JSON");
  add_json_flag(*cmd, o->json, o->output);
  cmd->add_option("--matching", o->matching,
                  "zone: distance to the transformed curve (ISO 1101); "
                  "paper: the paper's fixed nearest-point pairs")
      ->check(CLI::IsMember({"zone", "paper"}))
      ->capture_default_str();
  cmd->add_flag("--final", o->final_only,
                "One transform for the whole path: the form error of the "
                "finished contour, for every sample");
  cmd->add_option("--delta-max", o->delta_max, "Chord error of the ideal path's densification [mm]")
      ->check(checked_by(&pred::DensifyOptions::chord_mm))
      ->capture_default_str();
  cmd->add_flag("--quiet,-q", o->quiet, "No progress bar on a terminal, no table on stderr");
  o->read.add_to(*cmd);
  return [o]() {
    if (!distinct_outputs("estimate", {{"-o", o->output}, {"--summary", o->summary}})) return kExitUsage;
    auto out = open_outputs(o->output, o->summary, {o->trace, o->program, o->machine, o->ideal});
    if (!out) return kExitBadInput;
    const auto machine = load_machine_or_report(o->machine);
    if (!machine) return kExitBadInput;
    o->read.use_machine(*machine);
    // The trace's text and columns go once the poses are taken (a 1M-sample trace is 0.2 GB of
    // text and as much of columns).
    auto trace = read_log(o->trace, {}, o->columns);
    if (!trace) {
      report(trace.error());
      return kExitBadInput;
    }
    const auto actual = kin::trace_poses(*trace, *machine, false);
    if (!actual) {
      report(actual.error());
      return kExitBadInput;
    }
    const auto command = kin::trace_poses(*trace, *machine, true);
    if (!command) {
      report(command.error());
      return kExitBadInput;
    }
    for (auto* side : {&trace->command, &trace->actual}) {
      for (auto& column : *side) column = {};
    }
    for (auto* side : {&trace->tip_command, &trace->tip_actual}) {
      for (auto& column : *side) column = {};
    }
    // The ideal path: the original program's feed moves (the samples of its rapids are left
    // out), or the trace's command.
    kin::TracePoses ideal;
    std::vector<std::size_t> breaks;
    std::vector<std::size_t> rows(trace->size());  // the trace rows evaluated
    std::iota(rows.begin(), rows.end(), std::size_t{0});
    std::string source = o->trace + " (command)";
    if (!o->program.empty()) {
      auto loaded = load_program(o->program, o->read, nullptr, o->quiet);
      if (!loaded) return kExitBadInput;
      auto path = pred::build_path(loaded->program, loaded->toolpath, *machine);
      if (!path) {
        report(path.error());
        return kExitBadInput;
      }
      pred::DensifyOptions densify;
      densify.chord_mm = o->delta_max;
      pred::ProgrammedPath programmed = pred::programmed_path(*machine, *path, densify);
      if (programmed.tips.empty()) {
        report(pred::no_feed_moves(o->program).text());
        return kExitBadInput;
      }
      // A log without rapid or block columns: its feed rows found as compensate --measured finds them.
      rows =
          comp::log_feed_rows(*trace, *machine, *path, programmed, command->tips, comp::LogCheck{}.path_tolerance_mm);
      ideal = {std::move(programmed.tips), std::move(programmed.axes)};
      breaks = std::move(programmed.breaks);
      if (rows.size() < 2) {
        report(fmt::format("{}: error: {} samples outside the rapid moves of {}, at least 2 needed", o->trace,
                           rows.size(), o->program));
        return kExitBadInput;
      }
      source = o->program;
    } else {
      ideal = *command;
    }
    if (!o->ideal.empty()) {
      auto curve = load_design_curve(o->ideal);
      if (!curve) return kExitBadInput;
      ideal = {std::move(curve->tips), std::move(curve->axes)};
      breaks = std::move(curve->breaks);
      source = o->ideal;
    }
    const est::IdealPath path(ideal.tips, ideal.axes, {}, breaks);
    est::EstimateOptions options;
    options.zone.matching = o->matching == "paper" ? est::Matching::kPaper : est::Matching::kZone;
    options.final_only = o->final_only;
    est::ToolSamples samples = comp::samples_at(*command, *actual, rows);
    if (auto moves = est::require_motion(samples, o->trace); !moves) {
      report(moves.error());
      return kExitBadInput;
    }
    const est::Estimate result = [&] {
      Progress progress("estimate", o->quiet);
      options.progress = [&](std::size_t done, std::size_t total) { progress.update(done, total, "samples"); };
      return est::estimate(path, samples, options);
    }();

    // The errors CSV, in pieces of about 4 MB.
    std::string piece = est::errors_csv_header();
    Expected<void> written;
    for (std::size_t k = 0; k < result.samples.size() && written; ++k) {
      const est::SampleError& e = result.samples[k];
      const std::size_t r = rows[k];
      est::append_errors_row(piece, trace->t[r], trace->block.empty() ? 0 : trace->block[r], e);
      if (piece.size() >= (4u << 20)) written = out->main.write(std::exchange(piece, {}));
    }
    if (written) written = out->main.write(piece);
    if (!written) {
      report(written.error());
      return kExitBadInput;
    }

    const std::size_t n = result.samples.size();
    const est::RigidTransform& m = result.m;
    const est::ErrorStats st = est::error_stats(result.samples);
    using Extremes = est::ErrorStats::Extremes;
    const Extremes orientation{units::rad_to_deg(st.orientation_rad.max), units::rad_to_deg(st.orientation_rad.rms)};
    nlohmann::ordered_json j;
    j["trace"] = o->trace;
    j["ideal_path"] = {{"source", source}, {"points", ideal.tips.size()}, {"pieces", path.pieces()}};
    j["matching"] = o->matching;
    j["final"] = o->final_only;
    j["samples"] = n;
    auto stats = [](const Extremes& s) { return nlohmann::ordered_json{{"max", s.max}, {"rms", s.rms}}; };
    j["nd_mm"] = stats(st.nd);
    j["classic_mm"] = stats(st.classic);
    j["classic_tangent_mm"] = stats(st.tangent);
    j["classic_arc_mm"] = stats(st.arc);
    j["orient_err_deg"] = stats(orientation);
    j["xi_mm"] = result.xi;
    j["form_error_mm"] = 2 * result.xi;
    j["transform"] = {{"rx", m.rx}, {"ry", m.ry}, {"rz", m.rz}, {"tx", m.t.x()}, {"ty", m.t.y()}, {"tz", m.t.z()}};
    j["resolves"] = result.resolves;
    j["uncertified"] = result.uncertified;
    j["support"] = result.support;
    written = out->commit(json_text(j));
    if (!written) {
      report(written.error());
      return kExitBadInput;
    }
    std::string table = fmt::format("{}: {} samples against {} ({} points, {} pieces), matching {}{}\n", o->trace, n,
                                    source, ideal.tips.size(), path.pieces(), o->matching,
                                    o->final_only ? ", one transform for the whole path" : "");
    table += fmt::format("  {:<22} {:>12} {:>12}\n", "", "MAX", "RMS");
    auto row = [&](const char* name, const Extremes& s, const char* unit) {
      table += fmt::format("  {:<22} {:>12.6f} {:>12.6f} {}\n", name, s.max, s.rms, unit);
    };
    row("ND error", st.nd, "mm");
    row("classical error", st.classic, "mm");
    row("  tangent estimator", st.tangent, "mm");
    row("  three-point arc", st.arc, "mm");
    row("orientation error", orientation, "deg");
    table += fmt::format(
        "  form error 2 xi {:.6f} mm; M: R ({:.4f}, {:.4f}, {:.4f}) mrad, T ({:.4f}, "
        "{:.4f}, {:.4f}) mm; {} re-solves\n",
        2 * result.xi, m.rx * 1e3, m.ry * 1e3, m.rz * 1e3, m.t.x(), m.t.y(), m.t.z(), result.resolves);
    if (result.uncertified > 0) {  // a zone that may not be the minimum is said to be
      table += fmt::format(
          "  warning: {} of the re-solves could not be certified optimal (within {:g} mm); their "
          "zones may be larger than the minimum\n",
          result.uncertified, est::ZoneOptions{}.certificate_mm);
    }
    if (o->json) {
      std::cout << json_text(j);
    } else if (o->output != "-") {
      std::cout << table;
    } else if (!o->quiet) {
      std::cerr << table;
    }
    return kExitOk;
  };
}

}  // namespace ndcomp::cli
