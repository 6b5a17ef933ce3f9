// `ndcomp identify`: fit the servo drives' parameters to a log of command and actual positions.
#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "commands.hpp"
#include "ndcomp/core/files.hpp"
#include "ndcomp/core/json_text.hpp"
#include "ndcomp/core/progress.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/kinematics/trace.hpp"
#include "ndcomp/predictor/identify.hpp"

namespace ndcomp::cli {
namespace {

/// The machine file's own text (a shipped machine's compiled-in copy for a name).
Expected<std::string> machine_text(const std::string& path_or_name) {
  for (const auto& [name, text] : kin::builtin_machines()) {
    if (name == path_or_name) return text;
  }
  return read_file(path_or_name);
}

std::string fit_table(const pred::Identification& id) {
  std::string out = fmt::format("{} samples, {:.3f} s of log\n", id.samples, id.log_duration_s);
  for (const std::string& note : id.notes) out += note + "\n";
  for (const pred::AxisFit& a : id.axes) {
    const bool rotary = kin::is_rotary(a.axis);
    const double unit = rotary ? units::kDegPerRad : 1.0;
    out += fmt::format("axis {}: residual RMS {:.4g} -> {:.4g} {} ({} iterations, {})\n", kin::kAxisLetters[a.axis],
                       a.rms_start * unit, a.rms * unit, rotary ? "deg" : "mm", a.iterations,
                       a.converged ? "converged" : "NOT converged: " + a.termination);
    for (std::size_t i = 0; i < a.structures.size(); ++i) {
      const pred::StructureFit& st = a.structures[i];
      out += fmt::format("  structure {:<12} residual RMS {:>10.4g} {}, {} parameters, criterion {:>12.1f}{}{}\n",
                         st.structure.name(), st.rms * unit, rotary ? "deg" : "mm", st.parameters, st.criterion,
                         st.structure.delay ? fmt::format(", delay {:.1f} ms", st.delay_s * 1e3) : "",
                         i == a.chosen ? "  <- chosen" : "");
    }
    for (const pred::FittedValue& v : a.values) {
      const std::string sigma = std::isnan(v.sigma) ? "not determined" : fmt::format("+- {:.3g}", v.sigma);
      out += fmt::format("  {:<26} {:>12.6g} -> {:>12.6g} {:<16} {}{}\n", v.key, v.start, v.value, sigma,
                         pred::parameter_unit(v.key, rotary), v.well_determined() ? "" : "  (poorly determined)");
    }
  }
  return out;
}

nlohmann::json fit_json(const pred::Identification& id) {
  nlohmann::json j;
  j["samples"] = id.samples;
  j["log_duration_s"] = id.log_duration_s;
  j["notes"] = id.notes;
  j["axes"] = nlohmann::json::array();
  for (const pred::AxisFit& a : id.axes) {
    const bool rotary = kin::is_rotary(a.axis);
    const double unit = rotary ? units::kDegPerRad : 1.0;
    nlohmann::json axis{{"axis", std::string(1, kin::kAxisLetters[a.axis])},
                        {"unit", rotary ? "deg" : "mm"},
                        {"rms_start", a.rms_start * unit},
                        {"rms", a.rms * unit},
                        {"iterations", a.iterations},
                        {"converged", a.converged},
                        {"termination", a.termination},
                        {"structures", nlohmann::json::array()},
                        {"parameters", nlohmann::json::array()}};
    for (std::size_t i = 0; i < a.structures.size(); ++i) {
      const pred::StructureFit& st = a.structures[i];
      axis["structures"].push_back({{"structure", st.structure.name()},
                                    {"rms", st.rms * unit},
                                    {"parameters", st.parameters},
                                    {"delay_s", st.delay_s},
                                    {"criterion", st.criterion},
                                    {"chosen", i == a.chosen}});
    }
    for (const pred::FittedValue& v : a.values) {
      axis["parameters"].push_back({{"key", v.key},
                                    {"unit", pred::parameter_unit(v.key, rotary)},
                                    {"start", v.start},
                                    {"value", v.value},
                                    {"sigma", std::isnan(v.sigma) ? nlohmann::json(nullptr) : nlohmann::json(v.sigma)},
                                    {"well_determined", v.well_determined()}});
    }
    j["axes"].push_back(axis);
  }
  return j;
}

}  // namespace

Runner add_identify_command(CLI::App& app) {
  struct Options {
    std::string log;
    std::string machine = kin::kDefaultMachine;
    std::string output;
    std::vector<std::string> fit;
    int starts = 3;
    bool structure = false;
    bool json = false;
    bool quiet = false;
    kin::TraceColumns columns;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("identify",
                                     "Fit each axis' servo parameters to a log of "
                                     "command and actual positions; write the machine "
                                     "file with the fitted values");
  cmd->add_option("log", o->log,
                  "Log CSV: t, <AXIS>_cmd, <AXIS>_act, sampled at a constant "
                  "period ('-' for standard input)")
      ->required();
  add_columns_option(*cmd, o->columns);
  cmd->add_option("--machine,-m", o->machine,
                  "Machine file, or a shipped machine's name: the "
                  "starting values")
      ->capture_default_str();
  cmd->add_option("-o,--output", o->output, "Machine file with the fitted values")->required();
  std::string defaults;  // from the library's list, so that the help cannot drift from it
  for (const std::string_view key : pred::default_fit_keys())
    defaults += (defaults.empty() ? "" : ", ") + std::string(key);
  cmd->add_option("--fit", o->fit, "Servo keys to fit (default: " + defaults + ")")->delimiter(',');
  cmd->add_flag("--structure", o->structure,
                "Also choose each axis' drive structure: velocity loop PI or P, a pure delay or none (each "
                "fitted; the one of the least Schwarz criterion written)");
  cmd->add_option("--starts", o->starts,
                  "Starting points of the fit (the file's values, then "
                  "scaled by 0.5, 2, 0.75, 1.5)")
      ->check(checked_by(&pred::IdentifyOptions::starts))
      ->capture_default_str();
  cmd->add_flag("--json", o->json, "Print the fit as JSON (schema in the README)");
  cmd->add_flag("--quiet,-q", o->quiet, "No progress bar on a terminal");
  return [o]() {
    auto out = OutputFile::open(o->output, {.protected_inputs = {o->machine, o->log}});  // before the fit
    if (!out) {
      report(out.error());
      return kExitBadInput;
    }
    const auto machine = load_machine_or_report(o->machine);
    if (!machine) return kExitBadInput;
    kin::TraceRequirements needs;
    needs.min_rows = 100;
    const auto log = read_log(o->log, needs, o->columns);
    if (!log) {
      report(log.error());
      return kExitBadInput;
    }
    pred::IdentifyOptions options;
    options.keys = o->fit;
    options.starts = o->starts;
    options.choose_structure = o->structure;
    const auto id = [&] {
      Progress progress("identify", o->quiet);  // erased before anything else is printed
      options.progress = [&](std::size_t done, std::size_t axes) { progress.update(done, axes, "axes fitted"); };
      return pred::identify(*machine, *log, options);
    }();
    if (!id) {
      report(id.error());
      return kExitBadInput;
    }
    const auto original = machine_text(o->machine);
    if (!original) {
      report(original.error());
      return kExitBadInput;
    }
    auto written = out->write(pred::updated_machine_text(*original, *machine, *id));
    if (written) written = out->commit();
    if (!written) {
      report(written.error());
      return kExitBadInput;
    }
    if (o->json)
      std::cout << json_text(fit_json(*id));
    else
      std::cout << fit_table(*id);
    return kExitOk;
  };
}

}  // namespace ndcomp::cli
