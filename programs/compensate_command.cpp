// `ndcomp compensate`: correct a program offline against its predicted ND contouring error.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "commands.hpp"
#include "ndcomp/compensator/compensate.hpp"
#include "ndcomp/compensator/measured.hpp"
#include "ndcomp/core/files.hpp"
#include "ndcomp/core/json_text.hpp"
#include "ndcomp/core/progress.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/kinematics/trace.hpp"
#include "ndcomp/parser/resolve.hpp"

namespace ndcomp::cli {

namespace {

/// The fields of the compensate command a measured step reads.
template <class Options>
Expected<comp::Compensation> measured_step(const Options& o, const LoadedProgram& original, const LoadedProgram& ran,
                                           const kin::Machine& machine, std::optional<comp::MeasuredRun>& run) {
  // The ideal path: the ORIGINAL program's (or the design curve), whatever program the log is of.
  std::optional<est::IdealPath> own;
  if (!o.settings.ideal) {
    auto path = comp::ideal_path(original.program, original.toolpath, machine);
    if (!path) return path.failure();
    own.emplace(std::move(*path));
  }
  kin::TraceRequirements needs;
  for (int k = 0; k < kin::kAxisCount; ++k) needs.axes[static_cast<std::size_t>(k)] = machine.has_axis[k];
  const auto log = read_log(o.measured, needs, o.columns);
  if (!log) return log.failure();
  auto measured = comp::measured_run(*log, machine, ran.program, ran.toolpath, o.log_check);
  if (!measured) return measured.failure();
  run = std::move(*measured);
  return comp::compensate_measured(ran.program, ran.toolpath, machine, own ? *own : *o.settings.ideal, *run,
                                   o.settings);
}

/// Where two toolpaths move differently: the first move that does; empty where they move alike
/// (end points, arc centres and turns, feeds, modes, frames and tools to 1e-9 of their size).
std::string first_difference(const nc::Toolpath& a, const nc::Toolpath& b) {
  auto near = [](double x, double y) {
    return (std::isnan(x) && std::isnan(y)) || std::fabs(x - y) <= 1e-9 * std::max({1.0, std::fabs(x), std::fabs(y)});
  };
  if (a.moves.size() != b.moves.size()) return fmt::format("{} moves against {}", a.moves.size(), b.moves.size());
  for (std::size_t i = 0; i < a.moves.size(); ++i) {
    const nc::Move &u = a.moves[i], &v = b.moves[i];
    bool same = u.kind == v.kind && u.plane == v.plane && u.feed_mode == v.feed_mode &&
                u.tool_length == v.tool_length && u.flags == v.flags && near(u.feed, v.feed);
    const nc::Frame &f = a.frames[u.frame], &g = b.frames[v.frame];
    same = same && f.tool == g.tool && f.length_offset == g.length_offset && near(f.tool_length_mm, g.tool_length_mm) &&
           near(f.tool_offset_mm, g.tool_offset_mm);
    for (int k = 0; k < nc::kAxisCount; ++k) same = same && near(u.end[k], v.end[k]) && near(f.origin[k], g.origin[k]);
    if (same && u.arc != nc::kNone) {
      const nc::Arc &p = a.arcs[u.arc], &q = b.arcs[v.arc];
      same = p.turns == q.turns && near(p.center[0], q.center[0]) && near(p.center[1], q.center[1]) &&
             near(p.center[2], q.center[2]);
    }
    if (!same) return fmt::format("move {} differs", i + 1);
  }
  return "";
}

/// `--expand`: `program` as straight code (its nc::StraightCode, loaded with it), read back as
/// the program to correct, so that every run of a block run several times is corrected on its
/// own; nullopt where nothing ran more than once or through a call (the program is corrected as
/// it is). `header` says what was written out.
Expected<std::optional<LoadedProgram>> straight_program(const LoadedProgram& program, const ReadOptions& read,
                                                        std::string& header) {
  const nc::StraightCode& straight = program.straight;
  if (straight.control_runs == 0) return std::optional<LoadedProgram>{};  // no block ran twice either
  auto options = read.resolve_options();
  if (!options) return options.failure();
  nc::ParseResult parsed = nc::parse(program.program.file + " (written out straight)", straight.text);
  const nc::ResolveResult again = nc::resolve(parsed.program, *options);
  const std::string why = !parsed.ok()  ? parsed.diagnostics.front().format()
                          : !again.ok() ? again.diagnostics.front().format()
                                        : first_difference(program.toolpath, again.toolpath);
  if (!why.empty())
    return Error{
        fmt::format("internal error: the program written out straight does not run as the "
                    "program: {}",
                    why)};
  header = fmt::format(
      "written out straight by --expand: {} blocks from {} lines, {} control lines, calls and returns "
      "run{}{}",
      straight.blocks, program.program.blocks.size(), straight.control_runs,
      straight.repeated_lines.empty()
          ? ""
          : fmt::format("; lines {} ran up to {} times", straight.repeated_lines, straight.most_runs),
      straight.from_other_files == 0 ? ""
                                     : fmt::format("; {} blocks from subroutine files", straight.from_other_files));
  return std::optional<LoadedProgram>{LoadedProgram{std::move(parsed.program), again.toolpath, {}}};
}

}  // namespace

Runner add_compensate_command(CLI::App& app) {
  struct Options {
    std::string program;
    std::string machine = kin::kDefaultMachine;
    std::string output;
    std::string summary;
    std::string objective = "part";
    double cap_deg = 2.0;
    bool tip_only = false;
    bool quiet = false;
    bool json = false;
    bool expand = false;
    std::string ideal;
    std::string measured, measured_program;
    comp::LogCheck log_check;
    kin::TraceColumns columns;
    comp::CompensateOptions settings;
    ReadOptions read;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("compensate",
                                     "Correct a program offline: predict, measure the ND "
                                     "contouring error against the original path, move "
                                     "the block end points against it, repeat");
  cmd->add_option("program", o->program, "NC program ('-' for standard input)")->required();
  cmd->add_option("--machine,-m", o->machine, "Machine file, or a shipped machine's name")->capture_default_str();
  cmd->add_option("-o,--output", o->output, "Corrected program ('-' for standard output)")->required();
  cmd->add_option("--iterations", o->settings.max_iterations, "Predictions after the first, at most")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd->add_option("--tolerance", o->settings.tolerance_mm, "Stop once the objective's MAX is below this [mm]")
      ->check(checked_by(&comp::CompensateOptions::tolerance_mm))
      ->capture_default_str();
  cmd->add_option("--objective", o->objective,
                  "part: the part where it belongs and its form alike (the "
                  "larger of the classical and the ND error, each against the "
                  "original's); nd: the form alone, the part left where the best "
                  "fit puts it; classic: the classical contouring error alone")
      ->check(CLI::IsMember({"part", "nd", "classic"}))
      ->capture_default_str();
  cmd->add_option("--gain", o->settings.gain, "Share of the measured error moved per iteration, in (0, 1.5]")
      ->check(checked_by(&comp::CompensateOptions::gain))
      ->capture_default_str();
  cmd->add_option("--cap", o->settings.cap_mm, "Largest total correction of one point's tool tip [mm]")
      ->check(checked_by(&comp::CompensateOptions::cap_mm))
      ->capture_default_str();
  cmd->add_option("--cap-angle", o->cap_deg, "Largest total turn of one point's tool axis [deg]")
      ->check(checked_by(&comp::CompensateOptions::cap_rad, units::kRadPerDeg))
      ->capture_default_str();
  cmd->add_flag("--tip-only", o->tip_only,
                "Correct the tool tip alone: the rotary axes as programmed, the "
                "orientation error left as it is");
  cmd->add_option("--insert-tolerance", o->settings.insert_tolerance_mm,
                  "Insert a point inside a move where the error between its points bends away from a straight "
                  "line by more than this [mm]; 0: never")
      ->check(checked_by(&comp::CompensateOptions::insert_tolerance_mm))
      ->capture_default_str();
  cmd->add_option("--smoothing", o->settings.smoothing_mm,
                  "Half-width of the triangular average of each step along the path [mm]: longer is gentler "
                  "on the drives and on a machine unlike its model, shorter follows finer features")
      ->check(checked_by(&comp::CompensateOptions::smoothing_mm))
      ->capture_default_str();
  cmd->add_flag("--invert-tracking", o->settings.invert_tracking,
                "Move each point by the whole tracking error (lag along the path included) instead of the "
                "contour error: for comparison");
  cmd->add_option("--ideal", o->ideal,
                  "Design curve CSV (x, y, z [mm] of the tool tip in the workpiece frame, optionally the tool axis i, "
                  "j, k and a run number): every prediction is measured against it instead of the program's own "
                  "geometry; without i, j, k the tool axis is left as programmed (as --tip-only)")
      ->check(CLI::ExistingFile);
  auto* measured =
      cmd->add_option("--measured", o->measured,
                      "The machine in the loop: a log the controller recorded while it ran the program (t and every "
                      "axis' X_cmd, X_act ...; tool-tip columns optional): one step from its errors against the "
                      "program's ideal path, the model only as the sensitivity and the safety check")
          ->check(CLI::ExistingFile);
  cmd->add_option("--log-tolerance", o->log_check.path_tolerance_mm,
                  "How far the --measured log's command may lie from the program's path [mm] (the controller's own "
                  "blending); farther, it is taken for a log of another program")
      ->check(checked_by(&comp::LogCheck::path_tolerance_mm))
      ->capture_default_str()
      ->needs(measured);
  cmd->add_option("--measured-program", o->measured_program,
                  "The program the --measured log is of, corrected one step further (default: the program itself; "
                  "after the first run, the program the last step wrote)")
      ->check(CLI::ExistingFile)
      ->needs(measured);
  add_columns_option(*cmd, o->columns)->needs(measured);
  cmd->add_flag("--expand", o->expand,
                "Write loops and subprogram calls (o-words, M98, G65, macro B) out as straight code, so that each "
                "run of a block run several times is corrected on its own (the header says what was written out); "
                "without it such blocks stay as programmed");
  cmd->add_option("--summary", o->summary, "Summary JSON");
  add_json_flag(*cmd, o->json, o->output);
  cmd->add_flag("--quiet,-q", o->quiet, "No progress bar on a terminal, no table");
  o->read.add_to(*cmd);
  return [o]() {
    if (!distinct_outputs("compensate", {{"-o", o->output}, {"--summary", o->summary}})) return kExitUsage;
    o->settings.cap_rad = units::deg_to_rad(o->cap_deg);
    if (const auto why = o->settings.invalid()) {  // the library's own bounds, before any work
      report(fmt::format("ndcomp compensate: error: {}", *why));
      return kExitUsage;
    }
    auto out =
        open_outputs(o->output, o->summary, {o->program, o->machine, o->ideal, o->measured, o->measured_program});
    if (!out) return kExitBadInput;
    const auto machine = load_machine_or_report(o->machine);
    if (!machine) return kExitBadInput;
    o->read.use_machine(*machine);
    // --expand writes out the program corrected: the original, or the one the log is of.
    auto loaded = load_program(o->program, o->read, nullptr, o->quiet, o->expand && o->measured_program.empty());
    if (!loaded) return kExitBadInput;
    o->settings.objective = o->objective == "classic" ? comp::Objective::kClassic
                            : o->objective == "nd"    ? comp::Objective::kNd
                                                      : comp::Objective::kPart;
    o->settings.correct_orientation = !o->tip_only;
    std::optional<est::IdealPath> design;
    if (!o->ideal.empty()) {
      const auto curve = load_design_curve(o->ideal);
      if (!curve) return kExitBadInput;
      design.emplace(curve->tips, curve->axes, est::IdealPathOptions{}, curve->breaks);
      o->settings.ideal = &*design;
      if (curve->axes.empty()) o->settings.correct_orientation = false;  // no tool axis to turn towards
    }
    // The program corrected: the original, or (--measured-program) the one the log is of.
    std::optional<LoadedProgram> measured_program;
    if (!o->measured_program.empty()) {
      measured_program = load_program(o->measured_program, o->read, nullptr, o->quiet, o->expand);
      if (!measured_program) return kExitBadInput;
    }
    const LoadedProgram& as_read = measured_program ? *measured_program : *loaded;
    const std::string& ran_file = measured_program ? o->measured_program : o->program;
    const std::string& source = as_read.program.source;  // written back where nothing is improved
    std::string expanded;
    std::optional<LoadedProgram> straight;
    if (o->expand) {
      auto s = straight_program(as_read, o->read, expanded);
      if (!s) {
        report(s.error());
        return kExitInternal;
      }
      straight = std::move(*s);
      if (!straight)
        std::cerr << "ndcomp compensate: --expand: no loop or call ran; the program is corrected as it is\n";
    }
    const LoadedProgram& ran = straight ? *straight : as_read;
    std::optional<comp::MeasuredRun> run;
    const auto c = [&]() -> Expected<comp::Compensation> {
      Progress progress("compensate", o->quiet);  // erased before anything else is printed
      if (!o->measured.empty()) {
        progress.update(0, 1, "log");
        return measured_step(*o, *loaded, ran, *machine, run);
      }
      // The bar counts predictions as if all were made; the run may end sooner.
      const auto most = static_cast<std::size_t>(o->settings.max_iterations) + 1;
      progress.update(0, most, "predictions");
      o->settings.progress = [&](std::size_t k, std::size_t) { progress.update(k + 1, most, "predictions"); };
      return comp::compensate(ran.program, ran.toolpath, *machine, o->settings);
    }();
    if (!c) {
      report(c.error());
      return kExitBadInput;
    }
    // A program that could not be improved is written back unchanged, byte for byte.
    const std::string how = run ? fmt::format("one step from the log {}", o->measured)
                                : fmt::format("iteration {} of {}", c->best, c->iterations.size() - 1);
    std::vector<std::string> header{fmt::format(
        "ndcomp {} compensate: machine {}, objective {}{}{}, gain {}, cap {} mm {} deg, {}", kVersion, machine->name,
        o->objective, o->settings.correct_orientation ? "" : " (tool tip only)",
        o->ideal.empty() ? "" : ", ideal " + o->ideal, o->settings.gain, o->settings.cap_mm, o->cap_deg, how)};
    if (!expanded.empty()) header.push_back(expanded);
    const std::string text = c->best == 0 ? source : comp::corrected_text(ran.program, *c, std::move(header));
    // The corrected program must read back cleanly; anything else is a defect of ours.
    const nc::ParseResult again = nc::parse(o->output + " (corrected, not written)", text);
    // Read back as the program corrected was: its tool table, its subroutine files beside it.
    nc::ResolveOptions read_back = o->read.resolve_options().value();
    read_back.subroutine_path.push_back(std::filesystem::path(ran_file).parent_path().string());
    const nc::ResolveResult resolved = nc::resolve(again.program, read_back);
    if (!again.ok() || !resolved.ok()) {
      const auto& why = again.ok() ? resolved.diagnostics : again.diagnostics;
      std::cerr << "ndcomp: internal error: the corrected program does not read back cleanly: "
                << (why.empty() ? std::string("?") : why.front().format()) << "\n";
      return kExitInternal;
    }
    nlohmann::ordered_json j;
    j["program"] = o->program;
    if (run) {
      j["measured"] = {{"log", o->measured},
                       {"program", ran_file},
                       {"rows", run->rows},
                       {"feed_rows", run->samples.actual.size()},
                       {"period_s", run->period_s},
                       {"coverage", run->coverage},
                       {"command_offset_mm", run->command_offset_mm},
                       {"lag_s", run->lag_s},
                       {"noise_mm", run->noise_mm},
                       {"model_lag_s", c->model_lag_s}};
    }
    j["machine"] = machine->name;
    j["objective"] = o->objective;
    j["points"] = c->points;
    j["inserted"] = c->iterations[c->best].inserted;
    j["best"] = c->best;
    j["unchanged"] = c->unchanged.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(c->unchanged);
    j["stopped"] = comp::to_string(c->stopped);
    j["iterations"] = nlohmann::ordered_json::array();
    std::string table =
        fmt::format("{}: {} points corrected ({} of them in inserted blocks) on machine {}, objective {}\n", ran_file,
                    c->points, c->iterations[c->best].inserted, machine->name, o->objective);
    if (run) {
      table += fmt::format(
          "  log {}: {} rows at {:.4g} ms, {} on feed moves, their command within {:.4f} mm of the "
          "program's path over {:.1f} % of it; the actual tool tip lags the command by {:.1f} ms "
          "(model: {:.1f} ms); noise on the actual tool tip {:.4f} mm\n",
          o->measured, run->rows, 1000 * run->period_s, run->samples.actual.size(), run->command_offset_mm,
          100 * run->coverage, 1000 * run->lag_s, 1000 * c->model_lag_s, run->noise_mm);
    }
    table += fmt::format("  {:>4} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>11} {:>7} {:>8}\n", "iter", "ND MAX",
                         "ND RMS", "clas. MAX", "clas. RMS", "orient MAX", "form", "correction", "turn", "inserted");
    for (std::size_t k = 0; k < c->iterations.size(); ++k) {
      const comp::Iteration& i = c->iterations[k];
      if (!i.not_predicted.empty()) {
        table += fmt::format("  {:>4} not predicted (taken as worse): {}\n", k, i.not_predicted);
      } else {
        const std::string label = !run ? std::to_string(k) : k == 0 ? "log" : "model";
        table += fmt::format(
            "  {:>4} {:>10.6f} {:>10.6f} {:>10.6f} {:>10.6f} {:>10.4f} {:>10.6f} {:>11.6f} {:>7.4f} {:>8}{}\n", label,
            i.nd_max, i.nd_rms, i.classic_max, i.classic_rms, units::rad_to_deg(i.orientation_max_rad), i.form_error_mm,
            i.largest_correction_mm, units::rad_to_deg(i.largest_turn_rad), i.inserted,
            k == c->best      ? "  <- written"
            : i.worse.empty() ? ""
                              : "  worse: " + i.worse);
      }
      j["iterations"].push_back(
          {{"nd_max_mm", i.nd_max},
           {"nd_rms_mm", i.nd_rms},
           {"classic_max_mm", i.classic_max},
           {"classic_rms_mm", i.classic_rms},
           {"orient_max_deg", units::rad_to_deg(i.orientation_max_rad)},
           {"orient_rms_deg", units::rad_to_deg(i.orientation_rms_rad)},
           {"form_error_mm", i.form_error_mm},
           {"placement_mm", i.placement_mm},
           {"placement_deg", units::rad_to_deg(i.placement_rad)},
           {"worse", i.worse.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(i.worse)},
           {"largest_correction_mm", i.largest_correction_mm},
           {"largest_turn_deg", units::rad_to_deg(i.largest_turn_rad)},
           {"capped", i.capped},
           {"at_limit", i.at_limit},
           {"inserted", i.inserted},
           {"not_predicted",
            i.not_predicted.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(i.not_predicted)}});
    }
    table +=
        run ? "  (mm; orientation and turn in deg; log: errors of the logged path, model: of the corrected program "
              "predicted, against the original program's)\n"
            : "  (mm; orientation and turn in deg; errors of the predicted path against the original program's)\n";
    if (!c->unchanged.empty()) table += fmt::format("  the original is written back unchanged: {}\n", c->unchanged);
    if (const comp::Iteration& b = c->iterations[c->best]; o->objective == "nd" && c->best > 0) {
      table += fmt::format(
          "  warning: objective nd corrects the form only; the part is left where the best fit "
          "puts it: moved up to {:.6f} mm, turned {:.6f} deg\n",
          b.placement_mm, units::rad_to_deg(b.placement_rad));
    }
    if (const comp::Iteration& b = c->iterations[c->best]; b.capped > 0 || b.at_limit > 0) {
      table += fmt::format("  written: {} points held at the cap ({} mm, {} deg), {} held back at an axis limit\n",
                           b.capped, o->settings.cap_mm, o->cap_deg, b.at_limit);
    }
    Expected<void> written = out->main.write(text);
    if (written) written = out->commit(json_text(j));
    if (!written) {
      report(written.error());
      return kExitBadInput;
    }
    if (o->json) {
      std::cout << json_text(j);
    } else if (!o->quiet) {
      (o->output == "-" ? std::cerr : std::cout) << table;
    }
    return kExitOk;
  };
}

}  // namespace ndcomp::cli
