// `ndcomp report`: the HTML page comparing an original program with its compensated one.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "commands.hpp"
#include "ndcomp/core/files.hpp"
#include "ndcomp/core/progress.hpp"
#include "ndcomp/report/report.hpp"

namespace ndcomp::cli {

Runner add_report_command(CLI::App& app) {
  struct Options {
    std::string original, compensated, compensation, original_trace, compensated_trace, ideal;
    std::string machine = kin::kDefaultMachine;
    std::string output, png;
    bool quiet = false;
    kin::TraceColumns columns;
    ReadOptions read;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("report",
                                     "One self-contained HTML page: the original and the compensated "
                                     "program predicted on the machine, their errors, plots and the "
                                     "corrections (plots by gnuplot)");
  cmd->add_option("--original", o->original, "The original program")->required();
  cmd->add_option("--compensated", o->compensated, "The compensated program (as compensate wrote it)")->required();
  cmd->add_option("--machine,-m", o->machine, "Machine file, or a shipped machine's name")->capture_default_str();
  cmd->add_option("--compensation", o->compensation,
                  "The summary JSON compensate wrote (--summary): adds the convergence plot");
  cmd->add_option("--original-trace", o->original_trace,
                  "A measured trace (or log) of the original program on the machine, in place of its prediction");
  cmd->add_option("--compensated-trace", o->compensated_trace,
                  "A measured trace (or log) of the compensated program, in place of its prediction");
  add_columns_option(*cmd, o->columns);
  cmd->add_option("--ideal", o->ideal,
                  "Design curve CSV (as compensate --ideal): both programs measured against it instead of the "
                  "original's own geometry")
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", o->output, "The HTML page ('-' for standard output)")->required();
  cmd->add_option("--png", o->png, "Also write each plot as DIR/<plot>.png")->check(CLI::ExistingDirectory);
  cmd->add_flag("--quiet,-q", o->quiet, "No progress bar on a terminal");
  o->read.add_to(*cmd);
  return [o]() {
    std::vector<NamedOutput> outputs{{"-o", o->output}};
    for (const char* id : report::kPlotIds) {
      if (!o->png.empty())
        outputs.push_back({"--png", (std::filesystem::path(o->png) / (std::string(id) + ".png")).string()});
    }
    if (!distinct_outputs("report", outputs)) return kExitUsage;
    const auto machine = load_machine_or_report(o->machine);
    if (!machine) return kExitBadInput;
    o->read.use_machine(*machine);
    auto original = load_program(o->original, o->read, nullptr, o->quiet);
    auto compensated = load_program(o->compensated, o->read, nullptr, o->quiet);
    if (!original || !compensated) return kExitBadInput;
    nlohmann::json compensation;
    if (!o->compensation.empty()) {
      auto text = read_file(o->compensation);
      if (!text) {
        report(text.error());
        return kExitBadInput;
      }
      auto summary = report::read_compensation_summary(o->compensation, *text);
      if (!summary) {
        report(summary.error());
        return kExitBadInput;
      }
      compensation = std::move(*summary);
    }
    // The page is opened first, so that a refused output is told before the work; every file is
    // committed only once all are written in full.
    const WriteOptions protect{.protected_inputs = {o->original, o->compensated, o->machine, o->compensation,
                                                    o->original_trace, o->compensated_trace, o->ideal}};
    std::vector<OutputFile> files;
    auto open = [&](const std::string& path) {
      auto file = OutputFile::open(path, protect);
      if (!file) report(file.error());
      if (file) files.push_back(std::move(*file));
      return file.has_value();
    };
    if (!open(o->output)) return kExitBadInput;
    Progress progress("report", o->quiet);
    progress.phase("measuring the original program");
    auto ideal = comp::ideal_path(original->program, original->toolpath, *machine);
    if (!ideal) {
      report(ideal.error());
      return kExitBadInput;
    }
    if (!o->ideal.empty()) {
      const auto curve = load_design_curve(o->ideal);
      if (!curve) return kExitBadInput;
      ideal = est::IdealPath(curve->tips, curve->axes, est::IdealPathOptions{}, curve->breaks);
    }
    // Each run from its measured trace where one is given, else predicted.
    auto run = [&](const LoadedProgram& p, const std::string& trace_file) -> Expected<report::Run> {
      if (trace_file.empty()) return report::predict(p.program, p.toolpath, *machine, *ideal);
      const auto trace = read_log(trace_file, {}, o->columns);
      if (!trace) return trace.failure();
      return report::from_trace(*trace, *machine, p.program, p.toolpath, *ideal);
    };
    const auto before = run(*original, o->original_trace);
    if (!before) {
      report(before.error());
      return kExitBadInput;
    }
    progress.phase("measuring the compensated program");
    const auto after = run(*compensated, o->compensated_trace);
    if (!after) {
      report(after.error());
      return kExitBadInput;
    }
    const emit::DiffResult diff = emit::diff(original->program, original->toolpath, compensated->program,
                                             compensated->toolpath, report::tool_pose_of(*machine));
    const report::Inputs in{original->program,
                            compensated->program,
                            *machine,
                            *before,
                            *after,
                            diff,
                            compensation,
                            fmt::format("ndcomp {}", kVersion)};
    const std::vector<report::Plot> plots = report::plots(in);
    std::vector<std::string> svgs;
    std::vector<std::string> pngs;
    for (const report::Plot& p : plots) {
      progress.update(svgs.size(), plots.size(), "plots");
      auto svg = report::render(p, report::Format::kSvg);
      if (!svg) {
        report("ndcomp: " + svg.error());
        return kExitBadInput;
      }
      svgs.push_back(std::move(*svg));
      if (o->png.empty()) continue;
      auto png = report::render(p, report::Format::kPng);
      if (!png) {
        report("ndcomp: " + png.error());
        return kExitBadInput;
      }
      if (!open((std::filesystem::path(o->png) / (p.id + ".png")).string())) return kExitBadInput;
      pngs.push_back(std::move(*png));
    }
    Expected<void> written = files[0].write(report::html(in, plots, svgs));
    for (std::size_t k = 0; written && k < pngs.size(); ++k) written = files[k + 1].write(pngs[k]);
    for (std::size_t k = 0; written && k < files.size(); ++k) written = files[k].commit();
    if (!written) {
      report(written.error());
      return kExitBadInput;
    }
    return kExitOk;
  };
}

}  // namespace ndcomp::cli
