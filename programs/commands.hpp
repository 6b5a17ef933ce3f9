#pragma once
// Registration of the ndcomp subcommands. Each adds its CLI11 subcommand and returns the
// function that runs it once the command line is parsed.

#include <CLI/CLI.hpp>
#include <functional>

namespace ndcomp::cli {

using Runner = std::function<int()>;

Runner add_check_command(CLI::App& app);
Runner add_compensate_command(CLI::App& app);
Runner add_diff_command(CLI::App& app);
Runner add_estimate_command(CLI::App& app);
Runner add_identify_command(CLI::App& app);
Runner add_machine_command(CLI::App& app);
Runner add_report_command(CLI::App& app);
Runner add_simulate_command(CLI::App& app);
Runner add_testpiece_command(CLI::App& app);

}  // namespace ndcomp::cli
