// The ndcomp executable as a user runs it: exit codes, stdout/stderr, output files.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>

#include "ndcomp/core/files.hpp"
#include "ndcomp/kinematics/machine.hpp"
#include "test_support.hpp"

namespace ndcomp {
namespace {

namespace fs = std::filesystem;

struct RunResult {
  int code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("ndcomp_cli_test_{}", ::getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunResult ndcomp(const std::string& args) {
    const fs::path err = dir_ / "stderr.txt";
    const test::ShellRun run =
        test::run_shell(fmt::format("cd '{}' && '{}' {} 2>'{}'", NDCOMP_SOURCE_DIR, NDCOMP_EXE, args, err.string()));
    RunResult r{run.code, run.out, test::slurp(err)};
    fs::remove(err);
    return r;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) { ASSERT_TRUE(write_file_atomically(path(name), text)); }

  fs::path dir_;
};

constexpr const char* kExample = "examples/five_axis_demo.nc";

std::vector<std::string> shipped_machine_files() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(NDCOMP_SOURCE_DIR) / "machines"))
    names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST_F(Cli, UnknownMachineNameListsTheShippedOnes) {
  const RunResult r = ndcomp(fmt::format("simulate {} -m nosuch -o '{}'", kExample, path("t.csv")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, fmt::format("nosuch: error: no shipped machine is named 'nosuch' and no file has that name; the "
                               "shipped machines are {} ('ndcomp machine list')\n",
                               fmt::join(shipped_machine_files(), ", ")));
  EXPECT_FALSE(fs::exists(path("t.csv")));
}

TEST_F(Cli, MachineListHasALinePerShippedMachine) {
  const RunResult r = ndcomp("machine list");
  ASSERT_EQ(r.code, 0) << r.err;
  std::string expected;
  for (const std::string& name : shipped_machine_files()) {
    // The description as the file gives it.
    const std::string text = test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "machines" / (name + ".toml"));
    const std::size_t at = text.find("\ndescription = \"") + 16;
    expected += fmt::format("{:<12}{}{}\n", name, text.substr(at, text.find('"', at) - at),
                            name == "ab-table" ? " (default)" : "");
  }
  EXPECT_EQ(r.out, expected);
}

TEST_F(Cli, MachineCheckPassesTheShippedAndLocatesWhatIsWrong) {
  for (const std::string& name : shipped_machine_files()) {
    const RunResult r = ndcomp(fmt::format("machine check machines/{}.toml", name));
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find(fmt::format("machines/{}.toml: machine {} is valid: axes X Y Z", name, name)),
              std::string::npos)
        << r.out;
  }
  // What the reader refuses (the catalogue's message) ...
  const std::string bad = fmt::format("{}/bad_machines/bad_direction.toml", NDCOMP_TEST_DATA_DIR);
  const std::string first_line = test::slurp(bad).substr(0, test::slurp(bad).find('\n'));  // # error: L:C: message
  RunResult r = ndcomp(fmt::format("machine check '{}'", bad));
  EXPECT_EQ(r.code, 1);
  const std::string located = first_line.substr(first_line.find("error: ") + 7);
  const std::size_t colon = located.find(": ");
  EXPECT_NE(r.err.find(fmt::format("{}:{}: error: {}\n", bad, located.substr(0, colon), located.substr(colon + 2))),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(r.out.empty());
  // ... what only the predictor reads (a servo key) ...
  std::string text = test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "machines/ab-table.toml");
  const std::size_t gain = text.find("position_gain = 35");
  ASSERT_NE(gain, std::string::npos);
  const auto line_col = [&](std::size_t offset) {
    const std::size_t line =
        static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<long>(offset), '\n')) + 1;
    return fmt::format("{}:{}", line, offset - text.rfind('\n', offset));
  };
  write("m.toml", std::string(text).replace(gain, 18, "position_gain = -35"));
  r = ndcomp(fmt::format("machine check '{}'", path("m.toml")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, fmt::format("{}:{}: error: axes.X.servo.position_gain: must be positive [1/s], got -35\n",
                               path("m.toml"), line_col(gain + 16)));
  // ... and a drive whose discrete loop cannot settle (a position gain far above its velocity
  // loop's bandwidth): refused by every prediction too, with nothing written.
  write("m.toml", std::string(text).replace(gain, 18, "position_gain = 9000"));
  const std::string unstable = fmt::format(
      "{}:{}: error: axes.X.servo: the drive's loop does not settle at servo "
      "period 0.000125 s",
      path("m.toml"), line_col(gain + 16));
  r = ndcomp(fmt::format("machine check '{}'", path("m.toml")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.substr(0, unstable.size()), unstable) << r.err;
  r = ndcomp(fmt::format("simulate {} -m '{}' -o '{}'", kExample, path("m.toml"), path("t.csv")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.substr(0, unstable.size()), unstable) << r.err;
  EXPECT_FALSE(fs::exists(path("t.csv")));
}

TEST_F(Cli, MachineShowGivesTheFileValuesAndTheToolPoseAtAPose) {
  RunResult r = ndcomp("machine show ab-table --pose X10 Y20 Z-5 A30 B45");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("workpiece chain: base -> translate z by Z -> rotate x by A -> rotate y by B\n"),
            std::string::npos);
  EXPECT_NE(r.out.find("  A      -120.0000    120.0000     90.0000      360.0000   3600.0000  deg, deg/s"),
            std::string::npos)
      << r.out;
  EXPECT_NE(
      r.out.find(
          "\n  position_gain             1/s                       35         35         35         25         25\n"),
      std::string::npos)
      << r.out;
  EXPECT_NE(
      r.out.find(
          "\n  backlash                  mm | deg                   0          0          0      0.003      0.003\n"),
      std::string::npos)
      << r.out;
  // The paper's ab-table by hand: P_w = Ry(B)^T Rx(A)^T ((X, Y, -L) - (0, 0, Z)), axis = Ry(B)^T Rx(A)^T e_z.
  const double a = 30 * std::numbers::pi / 180, b = 45 * std::numbers::pi / 180;
  const Eigen::Matrix3d turn =
      (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()))
          .toRotationMatrix()
          .transpose();
  const Eigen::Vector3d tip = turn * Eigen::Vector3d(10, 20, -100 + 5), axis = turn * Eigen::Vector3d::UnitZ();
  EXPECT_NE(r.out.find(fmt::format("\npose X10 Y20 Z-5 A30 B45: tool tip ({:.4f}, {:.4f}, {:.4f}) mm, tool axis "
                                   "({:.6f}, {:.6f}, {:.6f}) in the workpiece frame\n",
                                   tip.x(), tip.y(), tip.z(), axis.x(), axis.y(), axis.z())),
            std::string::npos)
      << r.out;
  r = ndcomp("machine show ab-table --pose A130");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("in the workpiece frame; A 130.0000 deg is outside its limits -120.0000 .. 120.0000 deg\n"),
            std::string::npos)
      << r.out;
  for (const char* bad : {"C10", "A1 A2", "Q1", "X1e999", "X"}) {
    r = ndcomp(fmt::format("machine show ab-table --pose {}", bad));
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_NE(r.err.find("ndcomp machine show: error: --pose: "), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << bad;
  }
}

TEST_F(Cli, ProgramsWithoutFeedMovesAreRefusedWithNothingLeft) {
  // An empty file, an empty program between '%' lines, a dwell, a rapid: nothing to correct or
  // to hold against the original (these crashed compensate and report, issue 23).
  const std::vector<std::pair<std::string, std::string>> programs{
      {"empty.nc", ""}, {"percent.nc", "%\n%\n"}, {"dwell.nc", "G4 P1\n"}, {"rapid.nc", "G0 X10\n"}};
  for (const auto& [name, text] : programs) write(name, text);
  const std::string message = "error: the program has no feed moves: no path to measure against or to correct\n";
  for (const auto& [name, text] : programs) {
    SCOPED_TRACE(name);
    RunResult r =
        ndcomp(fmt::format("compensate '{}' -o '{}' --summary '{}'", path(name), path("out.nc"), path("s.json")));
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err, path(name) + ": " + message);
    r = ndcomp(
        fmt::format("report --original '{}' --compensated '{}' -o '{}' -q", path(name), path(name), path("r.html")));
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err, path(name) + ": " + message);
    // ... and as the compensated program of a good original.
    r = ndcomp(fmt::format("report --original {} --compensated '{}' -o '{}' -q", kExample, path(name), path("r.html")));
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err, path(name) + ": " + message);
  }
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, programs.size());  // the inputs only: no output, no temporary file
}

TEST_F(Cli, ExpansionBoundIsAnOptionOfEveryReadingCommand) {
  write("rep.nc", "G21 G90 G94 F100\nM98 P100 L99999999\nM30\nO100\nG91 G1 X0.001\nM99\n");
  const std::string message =
      path("rep.nc") +
      ":2:1: error: the program expands to more than 1000 moves (loops, "
      "subprogram repeats or canned-cycle pecks; reached at line 5); --max-moves raises the bound\n";
  for (const std::string cmd : {"check '{0}' --max-moves 1000", "simulate '{0}' --max-moves 1000 -o '{1}'",
                                "compensate '{0}' --max-moves 1000 -o '{1}'"}) {
    const RunResult r = ndcomp(fmt::format(fmt::runtime(cmd), path("rep.nc"), path("out")));
    EXPECT_EQ(r.code, 1) << cmd;
    EXPECT_EQ(r.err, message) << cmd;
    EXPECT_FALSE(fs::exists(path("out"))) << cmd;
  }
  EXPECT_EQ(ndcomp(fmt::format("check '{}' --max-moves 0", path("rep.nc"))).code, 2);
}

TEST_F(Cli, FileNamesThatAreNotUtf8AreWrittenAsReplacementCharactersInJson) {
  // JSON cannot hold the byte 0xff; it threw (exit 3) after compensate's whole run.
  const std::string name = path("\xff.nc");
  fs::copy_file(fs::path(NDCOMP_SOURCE_DIR) / kExample, name);
  RunResult r = ndcomp(fmt::format("check '{}' --json", name));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["file"], path("\xef\xbf\xbd.nc"));  // U+FFFD
  r = ndcomp(
      fmt::format("compensate '{}' --iterations 1 -q -o '{}' --summary '{}'", name, path("c.nc"), path("c.json")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(test::slurp(path("c.json")))["program"], path("\xef\xbf\xbd.nc"));
}

TEST_F(Cli, TwoOutputsOnOneFileAreAUsageError) {
  ASSERT_EQ(ndcomp(fmt::format("simulate {} -q -o '{}'", kExample, path("t.csv"))).code, 0);
  const std::vector<std::string> commands{
      fmt::format("compensate {} -q -o '{}' --summary '{}/./x.nc'", kExample, path("x.nc"), dir_.string()),
      fmt::format("estimate '{}' -q -o '{}' --summary '{}'", path("t.csv"), path("e.csv"), path("e.csv")),
      fmt::format("report --original {0} --compensated {0} -q -o '{1}' --png '{2}'", kExample, path("png/errors.png"),
                  path("png"))};
  fs::create_directory(path("png"));
  for (const std::string& cmd : commands) {
    const RunResult r = ndcomp(cmd);
    EXPECT_EQ(r.code, 2) << cmd;
    EXPECT_NE(r.err.find("name the same file"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(path("x.nc")));
  EXPECT_FALSE(fs::exists(path("e.csv")));
  EXPECT_TRUE(fs::is_empty(path("png")));
  // testpiece's input is its machine file.
  fs::copy_file(fs::path(NDCOMP_SOURCE_DIR) / "machines/ab-table.toml", path("m.toml"));
  const RunResult r = ndcomp(fmt::format("testpiece s-path -m '{0}' -o '{0}'", path("m.toml")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err,
            fmt::format("{0}: error: output would overwrite the input {0}; choose another output\n", path("m.toml")));
  EXPECT_EQ(test::slurp(path("m.toml")), test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "machines/ab-table.toml"));
}

TEST_F(Cli, CompensateSettingsOutOfTheLibrarysBoundsAreUsageErrors) {
  // Checked by CompensateOptions::invalid(), the bounds the library itself holds to.
  const std::vector<std::pair<std::string, std::string>> cases{
      {"--gain 2", "--gain: gain 2 should be in (0, 1.5]"},
      {"--gain 0", "--gain: gain 0 should be in (0, 1.5]"},
      {"--cap -1", "--cap: cap_mm -1 should be > 0"},
      {"--tolerance -0.1", "--tolerance: tolerance_mm -0.1 should be >= 0"},
      {"--smoothing x", "--smoothing: not a number: x"},
      {"--insert-tolerance -1", "--insert-tolerance: insert_tolerance_mm -1 should be >= 0"}};
  for (const auto& [option, message] : cases) {
    const RunResult r = ndcomp(fmt::format("compensate {} -q -o '{}' {}", kExample, path("x.nc"), option));
    EXPECT_EQ(r.code, 2) << option;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(path("x.nc")));
}

TEST_F(Cli, EveryCommandsBoundsAreTheLibrarysOwn) {
  // Checked by each options struct's invalid() (resolve, densify, identify, test pieces), and
  // counts as whole numbers within their type.
  const std::vector<std::pair<std::string, std::string>> cases{
      {"check examples/s-path.nc --max-errors 0", "--max-errors: max_errors 0 should be >= 1"},
      {"check examples/s-path.nc --max-errors 2.5", "--max-errors: not a whole number: 2.5"},
      {"check examples/s-path.nc --max-moves -3", "--max-moves: -3 is out of range"},
      {"check examples/s-path.nc --arc-tolerance 0", "--arc-tolerance: arc_radius_tolerance_mm 0 should be > 0"},
      {"estimate t.csv --program examples/s-path.nc -o e.csv --delta-max 2",
       "--delta-max: chord_mm 2 should be in [1e-7, 1]"},
      {"identify t.csv --starts 9 -o m.toml", "--starts: starts 9 should be in [1, 5]"},
      {"testpiece s-path --feed 0 -o x.nc", "--feed: feed_mm_per_min 0 should be > 0"},
      {"testpiece s-path --chord-tolerance 5 -o x.nc",
       "--chord-tolerance: chord_tolerance_mm 5 should be in [1e-6, 1]"}};
  for (const auto& [command, message] : cases) {
    const RunResult r = ndcomp(command);
    EXPECT_EQ(r.code, 2) << command;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  }
}

TEST_F(Cli, CompensateFromAMeasuredLogWritesTheNextProgram) {
  // The machine's log of the S-path (here the model's own trace, every column), one step.
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/s-path.nc -q -o '{}'", path("log.csv"))).code, 0);
  RunResult r = ndcomp(fmt::format("compensate examples/s-path.nc --measured '{}' -o '{}' --summary '{}'",
                                   path("log.csv"), path("next.nc"), path("next.json")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("   log   0.199209"), std::string::npos) << r.out;  // the log's figures: the model's prediction
  EXPECT_NE(r.out.find("  model "), std::string::npos) << r.out;
  const auto j = nlohmann::ordered_json::parse(test::slurp(path("next.json")));
  ASSERT_TRUE(j.contains("measured"));
  std::string keys;
  for (const auto& [key, value] : j["measured"].items()) keys += key + " ";
  EXPECT_EQ(keys, "log program rows feed_rows period_s coverage command_offset_mm lag_s noise_mm model_lag_s ");
  EXPECT_EQ(j["measured"]["feed_rows"], 16402);
  EXPECT_EQ(j["best"], 1);
  EXPECT_LT(j["iterations"][1]["nd_max_mm"].get<double>(), 0.1 * j["iterations"][0]["nd_max_mm"].get<double>());
  // The next run: the written program is the one the next log is of.
  ASSERT_EQ(ndcomp(fmt::format("simulate '{}' -q -o '{}'", path("next.nc"), path("log1.csv"))).code, 0);
  r = ndcomp(fmt::format("compensate examples/s-path.nc --measured '{}' --measured-program '{}' -q -o '{}'",
                         path("log1.csv"), path("next.nc"), path("next2.nc")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(path("next2.nc")));
}

TEST_F(Cli, CompensateRefusesALogThatIsNotOfTheProgramWithNothingWritten) {
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/butterfly.nc -q -o '{}'", path("other.csv"))).code, 0);
  RunResult r =
      ndcomp(fmt::format("compensate examples/s-path.nc --measured '{}' -q -o '{}'", path("other.csv"), path("x.nc")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("a log of another program?"), std::string::npos) << r.err;
  // A log without the B axis' columns.
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/s-path.nc -q -o '{}'", path("log.csv"))).code, 0);
  std::string text = test::slurp(path("log.csv")), cut;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::istringstream cs(line);
    for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
    std::string out;
    for (std::size_t i = 0; i < 3 + 10; ++i) {  // t block rapid and X..B _cmd, X..A _act (not B_act)
      if (i == 12) continue;
      out += (out.empty() ? "" : ",") + cells[i];
    }
    cut += out + "\n";
  }
  write("cut.csv", cut);
  r = ndcomp(fmt::format("compensate examples/s-path.nc --measured '{}' -q -o '{}'", path("cut.csv"), path("x.nc")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("B_act"), std::string::npos) << r.err;
  r = ndcomp(
      fmt::format("compensate examples/s-path.nc --measured-program examples/s-path.nc -q -o '{}'", path("x.nc")));
  EXPECT_EQ(r.code, 2);  // --measured-program needs --measured
  EXPECT_FALSE(fs::exists(path("x.nc")));
}

TEST_F(Cli, TestpieceExcitationRunsAtLeastTheDurationAskedFor) {
  // Whole cycles, each as long as the model runs it: at least 100 s, less than a cycle more.
  RunResult r = ndcomp(fmt::format("testpiece excitation -m head-table --duration 100 -o '{}'", path("e.nc")));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string text = test::slurp(path("e.nc"));
  const std::size_t at = text.find(" cycles of ");
  ASSERT_NE(at, std::string::npos) << text;
  const double cycle_s = std::stod(text.substr(at + 11));
  ASSERT_EQ(ndcomp(fmt::format("simulate '{}' -m head-table -q -o '{}'", path("e.nc"), path("t.csv"))).code, 0);
  const std::string trace = test::slurp(path("t.csv"));
  const std::size_t last = trace.rfind('\n', trace.size() - 2);
  const double duration = std::stod(trace.substr(last + 1));
  EXPECT_GE(duration, 100.0);
  EXPECT_LT(duration, 100.0 + cycle_s);
  r = ndcomp(fmt::format("testpiece excitation --write-ideal '{}' -o '{}'", path("c.csv"), path("x.nc")));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("an excitation program has no design"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("x.nc")));
}

TEST_F(Cli, OutputThroughALinkReplacesTheFileItNamesNeverTheLink) {
  write("real.nc", "old\n");
  fs::create_symlink("real.nc", path("link.nc"));
  ASSERT_EQ(ndcomp(fmt::format("testpiece butterfly -o '{}'", path("link.nc"))).code, 0);
  EXPECT_TRUE(fs::is_symlink(path("link.nc")));
  EXPECT_EQ(test::slurp(path("real.nc")), test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "examples/butterfly.nc"));
  // /dev/stdout (a link to /proc/self/fd/1) with standard output on a file: the file gets the
  // program, /dev/stdout stays a link (as root a rename over it replaced it).
  const bool linked = fs::is_symlink("/dev/stdout");  // as on Linux; a container may differ
  const std::string cmd = fmt::format("cd '{}' && '{}' testpiece butterfly -o /dev/stdout > '{}'", NDCOMP_SOURCE_DIR,
                                      NDCOMP_EXE, path("out.nc"));
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0);
  EXPECT_EQ(fs::is_symlink("/dev/stdout"), linked);
  EXPECT_EQ(test::slurp(path("out.nc")), test::slurp(path("real.nc")));
  // ... and on a pipe.
  const RunResult piped = ndcomp("testpiece butterfly -o /proc/self/fd/1");
  EXPECT_EQ(piped.code, 0) << piped.err;
  EXPECT_EQ(piped.out, test::slurp(path("real.nc")));
}

TEST_F(Cli, WriteErrorsOnStandardOutputAreErrors) {
  ASSERT_EQ(ndcomp(fmt::format("simulate {} -q -o '{}'", kExample, path("t.csv"))).code, 0);
  for (const std::string& args :
       {fmt::format("check {} --moves", kExample), fmt::format("check {} --json", kExample),
        fmt::format("diff {0} {0} --csv", kExample),
        fmt::format("estimate '{}' --program {} --final -q -o '{}' --json", path("t.csv"), kExample, path("e.csv")),
        fmt::format("compensate {} --iterations 1 -q -o '{}' --json", kExample, path("c.nc"))}) {
    const RunResult r = ndcomp(args + " > /dev/full");
    EXPECT_EQ(r.code, 1) << args;
    EXPECT_EQ(r.err, "ndcomp: error: cannot write standard output: No space left on device\n") << args;
  }
}

TEST_F(Cli, OutputsAreOpenedBeforeTheWork) {
  // A folder that cannot take the output is told at once, before the input is even read (it
  // was found after the whole run: 45 minutes for a long program).
  write("bad.nc", "G0 X1\nG2 X10 Y0 R2 F100\n");
  write("bad.csv", "t,q\n0,1\n");
  const std::string missing = path("no/such/dir/out");
  for (const std::string& cmd : {fmt::format("compensate '{}' -o '{}'", path("bad.nc"), missing),
                                 fmt::format("estimate '{}' -o '{}'", path("bad.csv"), missing),
                                 fmt::format("identify '{}' -o '{}'", path("bad.csv"), missing)}) {
    const RunResult r = ndcomp(cmd);
    EXPECT_EQ(r.code, 1) << cmd;
    EXPECT_EQ(r.err, missing + ": error: cannot create output: No such file or directory\n") << cmd;
  }
}

TEST_F(Cli, StandardInputIsAnInputToo) {
  write("in.nc", "G0 X1\n");
  const std::string cmd = fmt::format("cd '{}' && '{}' check - --emit '{}' < '{}' 2>'{}'", NDCOMP_SOURCE_DIR,
                                      NDCOMP_EXE, path("in.nc"), path("in.nc"), path("err.txt"));
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 1);
  EXPECT_EQ(test::slurp(path("err.txt")),
            path("in.nc") + ": error: output would overwrite the input (standard input); choose another output\n");
  EXPECT_EQ(test::slurp(path("in.nc")), "G0 X1\n");
}

TEST_F(Cli, MotionOfMoreThanADayIsRefusedAtItsBlock) {
  // A dwell of 31 years, a feed of 0.00001 mm/min: predictions that would run for years.
  write("dwell.nc", "G21 G90 G94\nG1 X10 F100\nG4 P1000000000\nG1 X20\n");
  write("slow.nc", "G21 G90 G94\nG1 X10 F0.00001\n");
  RunResult r = ndcomp(fmt::format("simulate '{}' -o '{}'", path("dwell.nc"), path("t.csv")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, path("dwell.nc") +
                       ":3: error: the program's motion lasts longer than 24 h by this block (1e+09 s "
                       "of it); is its feed or dwell what was meant?\n");
  r = ndcomp(fmt::format("compensate '{}' -o '{}'", path("slow.nc"), path("c.nc")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, path("slow.nc") +
                       ":2: error: the program's motion lasts longer than 24 h by this block (6e+07 s "
                       "of it); is its feed or dwell what was meant?\n");
  EXPECT_FALSE(fs::exists(path("t.csv")));
  EXPECT_FALSE(fs::exists(path("c.nc")));
}

TEST_F(Cli, CheckPrintsASummary) {
  const RunResult r = ndcomp(fmt::format("check {}", kExample));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("moves: rapid 7, linear 76, arc_cw 0, arc_ccw 4, dwell 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("axes: X Y Z A B"), std::string::npos);
  EXPECT_NE(r.out.find("extent A: -15.0000 .. 15.0000 deg"), std::string::npos);
}

TEST_F(Cli, CheckMovesIsCsv) {
  const RunResult r = ndcomp(fmt::format("check {} --moves", kExample));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.substr(0, r.out.find('\n')), "line,kind,X,Y,Z,A,B,C,cx,cy,cz,plane,feed_mode,feed,rtcp");
  // Line 11: first G93 block; C unused (empty); feed 1/min.
  EXPECT_NE(
      r.out.find("\n11,linear,39.847800,3.486200,-4.479100,1.307300,-0.057100,,,,,XY,inverse_time,171.887000,0\n"),
      std::string::npos)
      << r.out.substr(0, 600);
  EXPECT_NE(r.out.find(",arc_ccw,-10.000000,0.000000,-2.000000,0.000000,0.000000,,0.000000,0.000000,-2.000000,XY,per_"
                       "minute,300.000000,0\n"),
            std::string::npos);
}

TEST_F(Cli, EmitRoundTripIsByteIdentical) {
  const RunResult r = ndcomp(fmt::format("check {} --emit '{}'", kExample, path("out.nc")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(test::slurp(path("out.nc")), test::slurp(fs::path(NDCOMP_SOURCE_DIR) / kExample));
}

TEST_F(Cli, EmitNeverOverwritesTheInputUnlessAsked) {
  write("in.nc", "G0 X1\n");
  RunResult r = ndcomp(fmt::format("check '{0}' --emit '{0}'", path("in.nc")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("output would overwrite the input"), std::string::npos) << r.err;
  r = ndcomp(fmt::format("check '{0}' --emit '{0}' --in-place", path("in.nc")));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(test::slurp(path("in.nc")), "G0 X1\n");
}

TEST_F(Cli, BadProgramExitsOneWithLocatedErrorsAndNoOutput) {
  write("bad.nc", "G0 X1\nG2 X10 Y0 R2 F100\n");
  const RunResult r = ndcomp(fmt::format("check '{}' --emit '{}'", path("bad.nc"), path("out.nc")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, fmt::format("{}:2:11: error: R2.0000 mm is less than half the chord 4.5000 mm\n", path("bad.nc")));
  EXPECT_FALSE(fs::exists(path("out.nc")));
  EXPECT_TRUE(r.out.empty());
}

TEST_F(Cli, FullDiskIsAClearError) {
  RunResult r = ndcomp(fmt::format("check {} --emit /dev/full", kExample));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "/dev/full: error: cannot write output: No space left on device\n");
  r = ndcomp("testpiece s-path -o /dev/full");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "/dev/full: error: cannot write output: No space left on device\n");
}

TEST_F(Cli, MissingOutputDirectoryLeavesNothing) {
  const RunResult r = ndcomp(fmt::format("testpiece butterfly -o '{}'", path("no/such/dir/b.nc")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("cannot create output: No such file or directory"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("no")));
}

TEST_F(Cli, OutputsAreDeterministic) {
  // Same input, same output, byte for byte, run after run.
  for (const char* cmd : {"testpiece s-path -o -", "testpiece butterfly --rtcp -o -",
                          "check examples/s-path.nc --moves", "check examples/five_axis_demo.nc"}) {
    const RunResult a = ndcomp(cmd), b = ndcomp(cmd);
    ASSERT_EQ(a.code, 0) << cmd << ": " << a.err;
    EXPECT_EQ(a.out, b.out) << cmd;
    EXPECT_GT(a.out.size(), 100u) << cmd;
  }
}

TEST_F(Cli, OutputsDoNotDependOnTheThreadCount) {
  // identify fits its axes in parallel; the estimator verifies its zone and finds the samples'
  // nearest points in parallel (estimate --final, compensate, report). One worker and every
  // core: the same files, byte for byte.
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/five_axis_demo.nc -o '{}' -q", path("log.csv"))).code, 0);
  for (const char* threads : {"1", "0"}) {
    const std::string t(threads);
    RunResult r =
        ndcomp(fmt::format("--threads {} identify '{}' -o '{}' --starts 1 --fit position_gain,velocity_feedforward", t,
                           path("log.csv"), path("id" + t + ".toml")));
    ASSERT_EQ(r.code, 0) << r.err;
    r = ndcomp(fmt::format("--threads {} compensate examples/s-path.nc --iterations 1 -q -o '{}' --summary '{}'", t,
                           path("c" + t + ".nc"), path("c" + t + ".json")));
    ASSERT_EQ(r.code, 0) << r.err;
    r = ndcomp(
        fmt::format("--threads {} estimate '{}' --program examples/five_axis_demo.nc --final -q -o '{}' --summary '{}'",
                    t, path("log.csv"), path("e" + t + ".csv"), path("e" + t + ".json")));
    ASSERT_EQ(r.code, 0) << r.err;
    // (of the first compensated program both times: the page names it)
    r = ndcomp(fmt::format("--threads {} report --original examples/s-path.nc --compensated '{}' -q -o '{}'", t,
                           path("c1.nc"), path("r" + t + ".html")));
    ASSERT_EQ(r.code, 0) << r.err;
  }
  for (const char* name : {"id", "c", "e", "r"}) {
    for (const char* ext : {".toml", ".nc", ".json", ".csv", ".html"}) {
      const std::string a = path(std::string(name) + "1" + ext), b = path(std::string(name) + "0" + ext);
      if (!fs::exists(a)) continue;
      EXPECT_EQ(test::slurp(a), test::slurp(b)) << a;
      EXPECT_GT(test::slurp(a).size(), 100u) << a;
    }
  }
}

TEST_F(Cli, ReadmeCliReferenceMatchesHelp) {
  const std::string readme = test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "README.md");
  // Every subcommand that a --help lists, and theirs (scripts/update-cli-reference.py rewrites it).
  std::vector<std::string> commands{""};
  for (std::size_t next = 0; next < commands.size(); ++next) {
    const std::string cmd = commands[next];
    const RunResult r = ndcomp(cmd + "--help");
    ASSERT_EQ(r.code, 0);
    std::string help = r.out;
    while (!help.empty() && help.back() == '\n') help.pop_back();
    const std::string block = fmt::format("$ ndcomp {}--help\n{}\n```", cmd, help);
    EXPECT_NE(readme.find(block), std::string::npos)
        << "README's CLI reference is out of date for 'ndcomp " << cmd << "--help':\n"
        << block;
    std::size_t at = help.find("Subcommands:");
    while (at != std::string::npos && (at = help.find("\n  ", at)) != std::string::npos) {
      at += 3;
      commands.push_back(cmd + help.substr(at, help.find(' ', at) - at) + " ");
    }
  }
  EXPECT_GE(commands.size(), 13u);
}

TEST_F(Cli, CheckJsonSummaryAndDiagnostics) {
  RunResult r = ndcomp(fmt::format("check {} --json", kExample));
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["ok"], true);
  EXPECT_EQ(j["blocks"], 95);
  EXPECT_EQ(j["moves"]["arc_ccw"], 4);
  EXPECT_EQ(j["axes"], nlohmann::json::array({"X", "Y", "Z", "A", "B"}));
  EXPECT_EQ(j["extents"]["A"]["max"], 15.0);
  EXPECT_EQ(j["extents"]["A"]["unit"], "deg");
  EXPECT_NEAR(j["path_length_mm"]["feed"].get<double>(), 412.3161, 1e-4);
  write("bad.nc", "G0 X1\nG2 X5 R1 F1\n");
  r = ndcomp(fmt::format("check '{}' --json", path("bad.nc")));
  EXPECT_EQ(r.code, 1);
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["ok"], false);
  ASSERT_EQ(j["diagnostics"].size(), 1u);
  EXPECT_EQ(j["diagnostics"][0]["line"], 2);
  EXPECT_EQ(j["diagnostics"][0]["column"], 7);
  EXPECT_EQ(j["diagnostics"][0]["message"], "R1.0000 mm is less than half the chord 2.0000 mm");
}

TEST_F(Cli, TestpieceOptions) {
  RunResult r = ndcomp("testpiece s-path --chord-tolerance 0.01 --feed 2000 -o -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("feed 2000.0 mm/min, chord tolerance 0.0100 mm, 113 points)"), std::string::npos)
      << r.out.substr(0, 400);
  r = ndcomp("testpiece s-path -m head-table --rtcp -o -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("G43.4 H1\n"), std::string::npos);
  EXPECT_EQ(ndcomp("testpiece s-path --feed 0 -o -").code, 2);
  EXPECT_EQ(ndcomp("testpiece spiral -o -").code, 2);
  r = ndcomp("testpiece s-path -m /no/such.toml -o -");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "/no/such.toml: error: cannot open: No such file or directory\n");
  EXPECT_TRUE(r.out.empty());
}

TEST_F(Cli, StdinWorks) {
  const RunResult r = ndcomp("check - --moves < examples/five_axis_demo.nc");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_GT(r.out.size(), 1000u);
}

TEST_F(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(ndcomp("").code, 2);
  EXPECT_EQ(ndcomp("check").code, 2);
  EXPECT_EQ(ndcomp("check a.nc --no-such-option").code, 2);
  EXPECT_EQ(ndcomp("frobnicate").code, 2);
  EXPECT_EQ(ndcomp("check --help").code, 0);
}

TEST_F(Cli, MissingFileIsBadInput) {
  const RunResult r = ndcomp("check /nonexistent/x.nc");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "/nonexistent/x.nc: error: cannot open: No such file or directory\n");
}

TEST_F(Cli, DiffReportsChangesAndExitCode) {
  write("a.nc", "G1 X1.000 Y1.000 F100\nG1 X2.000\n");
  write("b.nc", "G1 X1.000 Y1.000 F100\nG1 X2.010\n");
  RunResult r = ndcomp(fmt::format("diff '{}' '{}'", path("a.nc"), path("a.nc")));
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(ndcomp(fmt::format("diff '{}' '{}' --exit-code", path("a.nc"), path("a.nc"))).code, 0);
  r = ndcomp(fmt::format("diff '{}' '{}' --exit-code", path("a.nc"), path("b.nc")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("same 1, changed 1, inserted 0, removed 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("X        0.010000     0.007071 mm"), std::string::npos) << r.out;
  r = ndcomp(fmt::format("diff '{}' '{}' --json", path("a.nc"), path("b.nc")));
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("\"changed\": 1"), std::string::npos);
  r = ndcomp(fmt::format("diff '{}' '{}' --csv", path("a.nc"), path("b.nc")));
  EXPECT_NE(r.out.find("2,2,changed,1,0.010000,0.000000,,,,"), std::string::npos) << r.out;
}

TEST_F(Cli, DiffWithAMachineComparesTheToolTip) {
  // Move X of one block of the S-path by 0.01 mm: on the ab-table X translates the tool, so
  // the tip moves 0.01 mm and the tool axis not at all.
  std::string text = test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "examples/s-path.nc");
  const std::string line = "G01 X-77.9409513 ";
  const auto at = text.find(line);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, line.size(), "G01 X-77.9309513 ");
  write("b.nc", text);
  const RunResult r = ndcomp(fmt::format("diff examples/s-path.nc '{}' --machine ab-table", path("b.nc")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("same 409, changed 1, inserted 0, removed 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("tip      0.010000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("axis     0.000000     0.000000 deg"), std::string::npos) << r.out;
  const RunResult j = ndcomp(fmt::format("diff examples/s-path.nc '{}' --machine ab-table --json", path("b.nc")));
  const auto json = nlohmann::json::parse(j.out);
  EXPECT_NEAR(json["tool"]["tip_max_abs_mm"].get<double>(), 0.01, 1e-12);
  EXPECT_NEAR(json["tool"]["axis_max_deg"].get<double>(), 0.0, 1e-12);
  EXPECT_EQ(json["blocks"][0]["b_line"], 8);
  const RunResult c = ndcomp(fmt::format("diff examples/s-path.nc '{}' --machine ab-table --csv", path("b.nc")));
  EXPECT_NE(c.out.find(",dtip,daxis_deg\n"), std::string::npos);
  EXPECT_NE(c.out.find(",0.010000,0.000000\n"), std::string::npos) << c.out;
}

}  // namespace
}  // namespace ndcomp

namespace ndcomp {
namespace {

/// Lines of a text, without the newlines.
std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t nl = text.find('\n', at);
    out.push_back(text.substr(at, nl - at));
    at = nl == std::string::npos ? text.size() : nl + 1;
  }
  return out;
}

TEST_F(Cli, SimulateWritesTheTraceCsvAndASummary) {
  RunResult r = ndcomp(fmt::format("simulate examples/s-path.nc -o '{}'", path("t.csv")));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string trace = test::slurp(path("t.csv"));
  const auto rows = lines_of(trace);
  ASSERT_GT(rows.size(), 10000u);
  EXPECT_EQ(rows[0],
            "t,block,rapid,X_cmd,Y_cmd,Z_cmd,A_cmd,B_cmd,X_act,Y_act,Z_act,A_act,B_act,"
            "x_cmd,y_cmd,z_cmd,i_cmd,j_cmd,k_cmd,x_act,y_act,z_act,i_act,j_act,k_act");
  EXPECT_EQ(rows[1].substr(0, 11), "0.0000,5,1,");  // the first move, a rapid, is on line 5
  // One summary line: duration, samples, the largest following error of every axis.
  const std::string samples = fmt::format("{} samples of 1 ms", rows.size() - 1);
  EXPECT_NE(r.err.find(samples), std::string::npos) << r.err;
  for (const char* axis : {" X ", " Y ", " Z ", " A ", " B "}) EXPECT_NE(r.err.find(axis), std::string::npos);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // Same input, same bytes; --period thins the rows.
  r = ndcomp(fmt::format("simulate examples/s-path.nc -o '{}'", path("again.csv")));
  ASSERT_EQ(r.code, 0);
  EXPECT_EQ(test::slurp(path("again.csv")), trace);
  r = ndcomp(fmt::format("simulate examples/s-path.nc --period 0.005 -o '{}'", path("thin.csv")));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto thin = lines_of(test::slurp(path("thin.csv")));
  EXPECT_EQ(thin.size() - 1, (rows.size() - 2) / 5 + 1);
  EXPECT_EQ(thin[2], rows[6]);
}

TEST_F(Cli, ToolTableFromTheMachineFileOrToolsFile) {
  // The same 150 mm tool from the machine file's [tools] or from --tools: the same trace; the
  // tip 50 mm further along the tool axis than the machine file's 100 mm tool puts it (the
  // test in tests/predictor says where exactly); --tools replaces [tools].
  write("p.nc", "T1 M6 G43 H1\nG21 G90 G94\nG00 X0 Y0 Z-20 A0 B0\nG01 X10 Y5 Z-10 A10 B20 F1000\nM30\n");
  write("m.toml",
        test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "machines/ab-table.toml") + "\n[tools]\nT1 = { length = 150.0 }\n");
  write("t.tbl", "T1 P1 Z150 ;150 mm\n");
  write("short.tbl", "T1 P1 Z120\n");
  const auto trace = [&](const std::string& options, const std::string& out) {
    const RunResult r = ndcomp(fmt::format("simulate '{}' {} -o '{}'", path("p.nc"), options, path(out)));
    EXPECT_EQ(r.code, 0) << r.err;
    return test::slurp(path(out));
  };
  const std::string from_machine = trace(fmt::format("-m '{}'", path("m.toml")), "a.csv");
  EXPECT_EQ(trace(fmt::format("--tools '{}'", path("t.tbl")), "b.csv"), from_machine);
  EXPECT_NE(trace("", "c.csv"), from_machine);
  EXPECT_NE(trace(fmt::format("-m '{}' --tools '{}'", path("m.toml"), path("short.tbl")), "d.csv"), from_machine);
  // A tool the table lacks, at its word.
  write("t2.nc", "G21\nT2 M6\nG01 X1 F100\n");
  const RunResult r =
      ndcomp(fmt::format("simulate '{}' -m '{}' -o '{}'", path("t2.nc"), path("m.toml"), path("e.csv")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("t2.nc:2:1: error: tool 2 is not in the tool table"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("e.csv")));
}

TEST_F(Cli, DesignCurveOfATestPieceIsTheIdealPathOfEstimateAndCompensate) {
  // testpiece writes the S-path's design (plunge, curve, retract) beside its program; the curve
  // is the README's: the bottom guide curve z = 0, y = 30 sin(2 pi u), x = 180 (u - 1/2).
  RunResult r = ndcomp(fmt::format("testpiece s-path -o '{}' --write-ideal '{}'", path("s.nc"), path("s.csv")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(test::slurp(path("s.nc")), test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "examples/s-path.nc"));
  const auto rows = lines_of(test::slurp(path("s.csv")));
  ASSERT_GT(rows.size(), 1000u);
  EXPECT_EQ(rows[0], "x,y,z,i,j,k");
  double off = 0;
  for (std::size_t k = 2; k + 1 < rows.size(); ++k) {  // without the plunge's and the retract's ends
    double x, y, z;
    ASSERT_EQ(std::sscanf(rows[k].c_str(), "%lf,%lf,%lf", &x, &y, &z), 3) << rows[k];
    const double u = x / 180 + 0.5;
    off = std::max({off, std::fabs(z), std::fabs(y - 30 * std::sin(2 * std::numbers::pi * u))});
  }
  EXPECT_LT(off, 1e-6);
  // estimate against it: within the program's 1 um chord of its own geometry.
  ASSERT_EQ(ndcomp(fmt::format("simulate '{}' -o '{}'", path("s.nc"), path("t.csv"))).code, 0);
  auto nd_max = [&](const std::string& ideal) {
    const RunResult e = ndcomp(fmt::format("estimate '{}' --program '{}' {} --final -o '{}' --json", path("t.csv"),
                                           path("s.nc"), ideal, path("e.csv")));
    EXPECT_EQ(e.code, 0) << e.err;
    return nlohmann::json::parse(e.out)["nd_mm"]["max"].get<double>();
  };
  const double own = nd_max(""), design = nd_max(fmt::format("--ideal '{}'", path("s.csv")));
  EXPECT_NEAR(design, own, 1e-3);
  EXPECT_NE(design, own);
  // compensate against it: never worse, and the written program cut >= 95 % against the curve.
  r = ndcomp(fmt::format("compensate '{}' --ideal '{}' -o '{}' --json", path("s.nc"), path("s.csv"), path("c.nc")));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto& first = j["iterations"][0];
  const auto& written = j["iterations"][j["best"].get<std::size_t>()];
  EXPECT_NEAR(first["nd_max_mm"].get<double>(), design, 1e-6);  // the trace CSV rounds the samples
  EXPECT_LT(written["nd_max_mm"].get<double>(), 0.05 * first["nd_max_mm"].get<double>());
  EXPECT_LT(written["classic_max_mm"].get<double>(), 0.05 * first["classic_max_mm"].get<double>());
  EXPECT_NE(test::slurp(path("c.nc")).find(fmt::format(", ideal {},", path("s.csv"))), std::string::npos);
  // report against it: the figures compensate gave.
  r = ndcomp(fmt::format("report --original '{}' --compensated '{}' --ideal '{}' -q -o '{}'", path("s.nc"),
                         path("c.nc"), path("s.csv"), path("r.html")));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string page = test::slurp(path("r.html"));
  for (const auto* it : {&first, &written}) {
    const std::string figure = fmt::format("ND MAX {:.2f} µm", 1e3 * (*it)["nd_max_mm"].get<double>());
    EXPECT_NE(page.find(figure), std::string::npos) << figure;
  }
}

TEST_F(Cli, SimulateRefusesBadInputWithoutWritingAnything) {
  struct Case {
    std::string args;
    int code;
    std::string message;
  };
  write("far.nc", "G21 G90\nG01 X400 F1000\n");
  write("bad.nc", "G21 G90\nG01 X1 Y F100\n");
  std::string servo_text;
  for (const auto& [name, text] : kin::builtin_machines()) {
    if (name == "ab-table") servo_text = text;
  }
  const std::size_t at = servo_text.find("position_gain = 35");
  const auto servo_line =
      1 + std::count(servo_text.begin(), servo_text.begin() + static_cast<std::ptrdiff_t>(at), '\n');
  write("servo.toml", servo_text.replace(at, 18, "position_gain = -35"));
  const std::string far = path("far.nc"), bad = path("bad.nc"), servo = path("servo.toml");
  for (const Case& c : {
           Case{fmt::format("simulate '{}'", far), 1,
                "far.nc:2: error: X 400.0000 mm is outside its limits -300.0000 .. 300.0000 mm"},
           Case{fmt::format("simulate '{}'", bad), 1, "bad.nc:2:"},
           Case{fmt::format("simulate examples/s-path.nc -m '{}'", servo), 1,
                fmt::format("servo.toml:{}:17: error: axes.X.servo.position_gain: must be positive [1/s], got -35",
                            servo_line)},
           Case{"simulate examples/s-path.nc --period 0.0015", 2, "--period 0.0015 s is not a whole multiple"},
       }) {
    const std::string& args = c.args;
    const RunResult r = ndcomp(fmt::format("{} -o '{}'", args, path("out.csv")));
    EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(path("out.csv"))) << c.args;
  }
}

/// The columns `keep` of a CSV text, in that order.
std::string columns_of(const std::string& csv, const std::vector<std::string>& keep) {
  const auto rows = lines_of(csv);
  std::vector<std::string> header;
  for (std::size_t b = 0, e; b <= rows[0].size(); b = e + 1) {
    e = std::min(rows[0].find(',', b), rows[0].size());
    header.push_back(rows[0].substr(b, e - b));
  }
  std::vector<std::size_t> index;
  for (const std::string& k : keep)
    index.push_back(static_cast<std::size_t>(std::find(header.begin(), header.end(), k) - header.begin()));
  std::string out;
  for (const std::string& row : rows) {
    std::vector<std::string> cells;
    for (std::size_t b = 0, e; b <= row.size(); b = e + 1) {
      e = std::min(row.find(',', b), row.size());
      cells.push_back(row.substr(b, e - b));
    }
    for (std::size_t i = 0; i < index.size(); ++i) out += (i ? "," : "") + cells.at(index[i]);
    out += '\n';
  }
  return out;
}

TEST_F(Cli, EveryCommandThatReadsALogReadsHalsamplersOutputThroughColumns) {
  // LinuxCNC's recording of a short program (tests/data/linuxcnc), and the same numbers as a trace
  // CSV written here: the sample number times the 1 ms servo period, the joints' columns by name.
  const std::string log = (test::data_dir() / "linuxcnc" / "five_axis_short.log").string();
  const std::string program = (test::data_dir() / "linuxcnc" / "five_axis_short.ngc").string();
  const std::string columns =
      "'t=$1:ms,X_cmd=$2,Y_cmd=$3,Z_cmd=$4,A_cmd=$5,B_cmd=$6,X_act=$7,Y_act=$8,Z_act=$9,A_act=$10,B_act=$11'";
  std::string named = "t,X_cmd,Y_cmd,Z_cmd,A_cmd,B_cmd,X_act,Y_act,Z_act,A_act,B_act\n";
  for (const std::string& line : lines_of(test::slurp(log))) {
    std::istringstream cells(line);
    std::vector<std::string> v;
    for (std::string c; cells >> c;) v.push_back(c);
    named += fmt::format("{}", std::stod(v[0]) * 1e-3);
    for (std::size_t i = 1; i <= 10; ++i) named += "," + v[i];
    named += '\n';
  }
  write("named.csv", named);
  auto same_output = [&](const std::string& command, const std::string& output) {
    const RunResult a =
        ndcomp(fmt::format(fmt::runtime(command), fmt::format("'{}' --columns {}", log, columns), path("a" + output)));
    ASSERT_EQ(a.code, 0) << command << a.err;
    const RunResult b = ndcomp(fmt::format(fmt::runtime(command), path("named.csv"), path("b" + output)));
    ASSERT_EQ(b.code, 0) << command << b.err;
    auto body = [](std::string text) {  // past a header naming the log; without a machine's name naming it
      if (const std::size_t name = text.find("\nname = \""); name != std::string::npos) {
        text.erase(name, text.find('\n', name + 1) - name);
      }
      return text.substr(text.find('\n'));
    };
    EXPECT_EQ(body(test::slurp(path("a" + output))), body(test::slurp(path("b" + output)))) << command;
  };
  same_output(fmt::format("estimate {{}} --program '{}' --final -q -o '{{}}'", program), ".csv");
  same_output(fmt::format("compensate '{}' --measured {{}} -q -o '{{}}'", program), ".ngc");
  same_output("identify {} -q -o '{}'", ".toml");
  // A map with a mistake is a usage error naming its entry; compensate reads one only with --measured.
  RunResult r = ndcomp(fmt::format("estimate '{}' --columns 'X_act=$2:deg' -o '{}'", log, path("x.csv")));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--columns: \"X_act=$2:deg\": \"deg\" is not a unit of X_act: mm um m in"), std::string::npos)
      << r.err;
  r = ndcomp(fmt::format("compensate '{}' --columns 't=$1' -o '{}'", program, path("x.ngc")));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--columns requires --measured"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("x.csv")));
  EXPECT_FALSE(fs::exists(path("x.ngc")));
}

TEST_F(Cli, EstimateOfALogWithoutBlockColumnsMeasuresItsCutsOnly) {
  // The S-path's trace as a controller logs it: time and axes, no rapid or block column. Its
  // rows on the rapid from home are found by walking the command along the program's moves;
  // taken as cuts, they were 100 mm off the path.
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/s-path.nc -q -o '{}'", path("t.csv"))).code, 0);
  write("log.csv", columns_of(test::slurp(path("t.csv")), {"t", "X_cmd", "Y_cmd", "Z_cmd", "A_cmd", "B_cmd", "X_act",
                                                           "Y_act", "Z_act", "A_act", "B_act"}));
  auto figures = [&](const std::string& trace) {
    const RunResult r = ndcomp(fmt::format("estimate '{}' --program examples/s-path.nc --final -q -o '{}' --json",
                                           path(trace), path("e.csv")));
    EXPECT_EQ(r.code, 0) << r.err;
    return nlohmann::json::parse(r.out);
  };
  const auto marked = figures("t.csv"), walked = figures("log.csv");
  EXPECT_EQ(marked["samples"], 16402);
  EXPECT_NEAR(walked["samples"].get<double>(), 16402, 0.02 * 16402);
  for (const char* key : {"nd_mm", "classic_mm"}) {
    EXPECT_NEAR(walked[key]["max"].get<double>(), marked[key]["max"].get<double>(),
                0.01 * marked[key]["max"].get<double>())
        << key;
  }
}

TEST_F(Cli, NoOutputOverAnyInput) {
  // Every input of a command is protected, not only its first: estimate's --program too.
  const std::string program = "G90 G21 G94\nG0 X0 Y0 Z0 A0 B0\nG1 X20 Y5 A5 F2000\nM30\n";
  write("p.nc", program);
  ASSERT_EQ(ndcomp(fmt::format("simulate '{}' -o '{}'", path("p.nc"), path("t.csv"))).code, 0);
  for (const std::string& output :
       {fmt::format("-o '{}'", path("p.nc")), fmt::format("-o '{}' --summary '{}'", path("e.csv"), path("p.nc"))}) {
    const RunResult r = ndcomp(fmt::format("estimate '{}' --program '{}' {}", path("t.csv"), path("p.nc"), output));
    EXPECT_EQ(r.code, 1) << output;
    EXPECT_NE(r.err.find(fmt::format("would overwrite the input {}", path("p.nc"))), std::string::npos) << r.err;
    EXPECT_EQ(test::slurp(path("p.nc")), program) << output;
  }
}

TEST_F(Cli, EstimateWritesErrorsSummaryAndTable) {
  // Every 4th period: a quarter of the samples, the estimate's cost.
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/s-path.nc --period 0.004 -o '{}'", path("t.csv"))).code, 0);
  const std::string args = fmt::format("estimate '{}' --program examples/s-path.nc -o '{}' --summary '{}'",
                                       path("t.csv"), path("e.csv"), path("s.json"));
  RunResult r = ndcomp(args);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = lines_of(test::slurp(path("e.csv")));
  EXPECT_EQ(rows[0], "t,block,nd,ex,ey,ez,orient_err,classic,xi,rx,ry,rz,tx,ty,tz,classic_tangent,classic_arc");
  const auto trace = lines_of(test::slurp(path("t.csv")));
  // The rows of the rapid move (line 5) are left out: the plunge on line 6 comes first.
  const auto rapid = static_cast<std::size_t>(std::count_if(
      trace.begin() + 1, trace.end(), [](const std::string& l) { return l.substr(l.find(',') + 1, 2) == "5,"; }));
  EXPECT_GT(rapid, 100u);
  EXPECT_EQ(rows.size(), trace.size() - rapid);
  EXPECT_EQ(rows[1].substr(rows[1].find(',') + 1, 2), "6,");
  const auto j = nlohmann::json::parse(test::slurp(path("s.json")));
  EXPECT_EQ(j["samples"], rows.size() - 1);
  EXPECT_EQ(j["matching"], "zone");
  const double nd_max = j["nd_mm"]["max"], xi = j["xi_mm"];
  EXPECT_GT(nd_max, 0.01);
  EXPECT_LE(nd_max, xi + 1e-9);
  EXPECT_DOUBLE_EQ(j["form_error_mm"].get<double>(), 2 * xi);
  EXPECT_LT(xi, j["classic_mm"]["max"].get<double>());
  for (const char* row : {"ND error", "classical error", "tangent estimator", "three-point arc", "orientation error",
                          "form error 2 xi"}) {
    EXPECT_NE(r.out.find(row), std::string::npos) << r.out;
  }
  // Same input, same bytes.
  const std::string first = test::slurp(path("e.csv")), summary = test::slurp(path("s.json"));
  ASSERT_EQ(ndcomp(args).code, 0);
  EXPECT_EQ(test::slurp(path("e.csv")), first);
  EXPECT_EQ(test::slurp(path("s.json")), summary);
  // The paper's matching and the whole-path evaluation.
  r = ndcomp(fmt::format("estimate '{}' --program examples/s-path.nc --matching paper --final -o '{}' --summary '{}'",
                         path("t.csv"), path("p.csv"), path("p.json")));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto p = nlohmann::json::parse(test::slurp(path("p.json")));
  EXPECT_EQ(p["matching"], "paper");
  EXPECT_EQ(p["final"], true);
  EXPECT_GE(p["xi_mm"].get<double>(), xi - 1e-9);
}

TEST_F(Cli, EstimateTakesToolTipColumnsOrAxisColumns) {
  // Every 4th period: a quarter of the samples (the estimate over them is this test's cost).
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/butterfly.nc --period 0.004 -o '{}'", path("t.csv"))).code, 0);
  const std::string trace = test::slurp(path("t.csv"));
  // t and the tool-tip columns alone: the ideal path is the trace's command.
  write("only.csv", columns_of(trace, {"t", "x_cmd", "y_cmd", "z_cmd", "i_cmd", "j_cmd", "k_cmd", "x_act", "y_act",
                                       "z_act", "i_act", "j_act", "k_act"}));
  RunResult r =
      ndcomp(fmt::format("estimate '{}' -o '{}' --summary '{}'", path("only.csv"), path("e0.csv"), path("s0.json")));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto only = nlohmann::json::parse(test::slurp(path("s0.json")));
  EXPECT_EQ(only["samples"], lines_of(trace).size() - 1);
  EXPECT_EQ(only["ideal_path"]["points"], lines_of(trace).size() - 1);
  // Every row's M(tau) holds its own sample within its zone xi(tau).
  const auto rows = lines_of(test::slurp(path("e0.csv")));
  std::size_t outside = 0;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    double cell[9];
    std::size_t at = 0;
    for (double& c : cell) {
      const std::size_t end = rows[k].find(',', at);
      c = std::stod(rows[k].substr(at, end - at));
      at = end + 1;
    }
    outside += cell[2] > cell[8] + 2e-9 ? 1 : 0;  // nd, xi
  }
  EXPECT_EQ(outside, 0u);
  // The tool-tip columns, or the axis columns through the machine: the same poses (the trace's
  // tool tips are rounded to 1 nm), the same errors against the program.
  write("tips.csv", columns_of(trace, {"t", "block", "x_cmd", "y_cmd", "z_cmd", "i_cmd", "j_cmd", "k_cmd", "x_act",
                                       "y_act", "z_act", "i_act", "j_act", "k_act"}));
  write("axes.csv", columns_of(trace, {"t", "block", "X_cmd", "Y_cmd", "Z_cmd", "A_cmd", "B_cmd", "X_act", "Y_act",
                                       "Z_act", "A_act", "B_act"}));
  r = ndcomp(fmt::format("estimate '{}' --program examples/butterfly.nc -o '{}' --summary '{}'", path("tips.csv"),
                         path("e1.csv"), path("s1.json")));
  ASSERT_EQ(r.code, 0) << r.err;
  r = ndcomp(fmt::format("estimate '{}' --program examples/butterfly.nc -m ab-table -o '{}' --summary '{}'",
                         path("axes.csv"), path("e2.csv"), path("s2.json")));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto a = nlohmann::json::parse(test::slurp(path("s1.json"))),
             b = nlohmann::json::parse(test::slurp(path("s2.json")));
  EXPECT_EQ(a["samples"], b["samples"]);
  EXPECT_NEAR(a["nd_mm"]["max"].get<double>(), b["nd_mm"]["max"].get<double>(), 1e-5);
  EXPECT_NEAR(a["classic_mm"]["max"].get<double>(), b["classic_mm"]["max"].get<double>(), 1e-5);
  EXPECT_GT(a["classic_mm"]["max"].get<double>(), 0.01);
}

TEST_F(Cli, InterruptLeavesNoPartialOrTemporaryFile) {
  // A program long enough that the trace is still being written when the signal comes: sent
  // once the temporary output exists, it must be gone afterwards, with a message and 128 + n.
  std::string program = "G21 G90 G94 G17\nG00 X0 Y0 Z0 A0 B0\n";
  for (int i = 0; i < 100000; ++i) {
    program += fmt::format("G01 X{:.3f} Y{:.3f} F3000\n", 20 * std::cos(i * 0.01), 20 * std::sin(i * 0.01));
  }
  std::filesystem::create_directory(path("out"));
  write("big.nc", program);
  for (const char* signal : {"INT", "TERM"}) {
    const std::string cmd = fmt::format(
        "'{0}' simulate '{1}' -o '{2}/t.csv' 2>'{3}' & pid=$!; n=0; "
        "while ! ls '{2}'/.t.csv.ndcomp-* >/dev/null 2>&1 && [ $n -lt 600 ]; do sleep 0.05; n=$((n+1)); done; "
        "ls '{2}'/.t.csv.ndcomp-* >/dev/null 2>&1 && seen=1; kill -{4} $pid; wait $pid; echo $? $seen >'{5}'",
        NDCOMP_EXE, path("big.nc"), path("out"), path("err.txt"), signal, path("rc.txt"));
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    EXPECT_EQ(test::slurp(path("rc.txt")), std::string(signal) == "INT" ? "130 1\n" : "143 1\n") << signal;
    EXPECT_NE(test::slurp(path("err.txt")).find("ndcomp: interrupted; unfinished output files removed"),
              std::string::npos);
    EXPECT_TRUE(std::filesystem::is_empty(path("out"))) << signal;
  }
  EXPECT_EQ(test::slurp(path("big.nc")), program);  // the input untouched
}

TEST_F(Cli, ProgressLineOnlyOnATerminalAndNeverWhenQuiet) {
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/s-path.nc -o '{}'", path("t.csv"))).code, 0);
  // A pseudo-terminal from script(1): the line is drawn, then erased before the table.
  auto on_terminal = [&](const std::string& args) {
    const std::string cmd = fmt::format("cd '{}' && script -qec \"'{}' {}\" '{}' >/dev/null 2>&1", NDCOMP_SOURCE_DIR,
                                        NDCOMP_EXE, args, path("typescript"));
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return test::slurp(path("typescript"));
  };
  const std::string args =
      fmt::format("estimate '{}' --program examples/s-path.nc -o '{}'", path("t.csv"), path("e.csv"));
  // The samples the estimate sees: the trace's rows less its rapid ones.
  std::size_t n = 0;
  for (const std::string& row : lines_of(test::slurp(path("t.csv")))) {
    const std::size_t a = row.find(','), b = row.find(',', a + 1);  // t,block,rapid,...
    n += row.compare(b + 1, 2, "0,") == 0 ? 1 : 0;
  }
  std::string shown = on_terminal(args);
  EXPECT_NE(shown.find(fmt::format("\restimate: [{:24}]   0 % 0 of {} samples\033[K", "", n)), std::string::npos)
      << shown;
  EXPECT_NE(shown.find(fmt::format("\r\033[K{}: {} samples against", path("t.csv"), n)), std::string::npos) << shown;
  shown = on_terminal(args + " --quiet --final");
  EXPECT_EQ(shown.find("estimate: "), std::string::npos) << shown;
  EXPECT_NE(shown.find(fmt::format("{} samples against", n)), std::string::npos) << shown;
  shown = on_terminal(fmt::format("simulate examples/s-path.nc --quiet -o '{}'", path("u.csv")));
  EXPECT_EQ(shown.find("simulate: "), std::string::npos) << shown;
  EXPECT_EQ(shown.find("samples of 1 ms"), std::string::npos) << shown;
  EXPECT_EQ(test::slurp(path("u.csv")), test::slurp(path("t.csv")));
  // Compensate: a line per prediction, erased before the table; --quiet: neither.
  const std::string compensate = fmt::format("compensate examples/s-path.nc -o '{}'", path("c.nc"));
  shown = on_terminal(compensate + " --iterations 2");
  EXPECT_NE(shown.find(fmt::format("\rcompensate: [{:24}]   0 % 0 of 3 predictions\033[K", "")), std::string::npos)
      << shown;
  EXPECT_NE(shown.find(" of 3 predictions, "), std::string::npos) << shown;  // with the rate and the time left
  EXPECT_NE(shown.find(" left\033[K"), std::string::npos) << shown;
  EXPECT_NE(shown.find("\r\033[Kexamples/s-path.nc: "), std::string::npos) << shown;
  shown = on_terminal(compensate + " --quiet --iterations 1");
  EXPECT_EQ(shown.find("compensate: "), std::string::npos) << shown;
  EXPECT_EQ(shown.find("ND MAX"), std::string::npos) << shown;
  // Identify: a line as its axes finish; --quiet: none.
  const std::string identify =
      fmt::format("identify '{}' -o '{}' --starts 1 --fit position_gain", path("t.csv"), path("i.toml"));
  shown = on_terminal(identify);
  EXPECT_NE(shown.find(fmt::format("\ridentify: [{:24}]   0 % 0 of 5 axes fitted\033[K", "")), std::string::npos)
      << shown;
  EXPECT_EQ(on_terminal(identify + " --quiet").find("identify: "), std::string::npos);
  // Report (of a short program against itself): its steps, then a bar over its plots; --quiet: none.
  write("p.nc", "G90 G21 G94\nG0 X0 Y0 Z0 A0 B0\nG1 X20 Y5 A5 F2000\nG1 X40 Y0 B5\nM30\n");
  const std::string report =
      fmt::format("report --original '{0}' --compensated '{0}' -o '{1}'", path("p.nc"), path("r.html"));
  shown = on_terminal(report);
  EXPECT_NE(shown.find("\rreport: measuring the original program\033[K"), std::string::npos) << shown;
  EXPECT_NE(shown.find(fmt::format("\rreport: [{:24}]   0 % 0 of 5 plots\033[K", "")), std::string::npos) << shown;
  EXPECT_EQ(on_terminal(report + " --quiet").find("report: "), std::string::npos);
  // Not a terminal (the other tests): no progress line, the summary alone.
  const RunResult r = ndcomp(fmt::format("simulate examples/s-path.nc -o '{}'", path("v.csv")));
  EXPECT_EQ(r.err.find("simulate: "), std::string::npos) << r.err;
  EXPECT_EQ(ndcomp(compensate + " --iterations 1").err.find("compensate: "), std::string::npos);
}

TEST_F(Cli, JsonOnStandardOutputIsTheSummary) {
  // estimate and compensate --json: the summary JSON (as --summary writes it) in place of the
  // table; with -o -, which takes standard output, a usage error.
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/s-path.nc --period 0.004 -o '{}'", path("t.csv"))).code, 0);
  RunResult e = ndcomp(fmt::format("estimate '{}' --program examples/s-path.nc -o '{}' --summary '{}' --json",
                                   path("t.csv"), path("e.csv"), path("e.json")));
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(e.out, test::slurp(path("e.json")));
  EXPECT_TRUE(nlohmann::json::parse(e.out).contains("nd_mm"));
  RunResult c = ndcomp(fmt::format("compensate examples/s-path.nc --iterations 1 -o '{}' --summary '{}' --json",
                                   path("c.nc"), path("c.json")));
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_EQ(c.out, test::slurp(path("c.json")));
  EXPECT_EQ(nlohmann::json::parse(c.out)["iterations"].size(), 2u);
  for (const char* command : {"estimate t.csv --program examples/s-path.nc", "compensate examples/s-path.nc"}) {
    RunResult bad = ndcomp(fmt::format("{} -o - --json", command));
    EXPECT_EQ(bad.code, 2) << command;
    EXPECT_NE(bad.err.find("--json"), std::string::npos) << bad.err;
    EXPECT_TRUE(bad.out.empty()) << bad.out;
  }
}

TEST_F(Cli, ReportWritesOnePageOrNothing) {
  // A short five-axis program against itself: a page with every plot but the convergence (no
  // summary given).
  write("p.nc", "G90 G21 G94\nG0 X0 Y0 Z0 A0 B0\nG1 X20 Y5 A5 F2000\nG1 X40 Y0 B5\nG1 X60 Y10 A0\nM30\n");
  const std::string args = fmt::format("report --original '{0}' --compensated '{0}'", path("p.nc"));
  RunResult r = ndcomp(fmt::format("{} -o '{}'", args, path("r.html")));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const std::string page = test::slurp(path("r.html"));
  for (const char* id : {"plot-errors", "plot-chromatogram", "plot-following", "plot-corrections", "no-convergence"}) {
    EXPECT_NE(page.find(fmt::format("id=\"{}\"", id)), std::string::npos) << id;
  }
  EXPECT_NE(page.find("no block changed"), std::string::npos);  // the corrections plot says so
  // A summary that is not JSON, or not compensate's: file:line:column, exit 1, no page.
  write("bad.json", "{\n  \"best\": 1,\n  \"iterations\": [1, 2\n}\n");
  write("other.json", "{\"nd_mm\": {}}\n");
  r = ndcomp(fmt::format("{} --compensation '{}' -o '{}'", args, path("bad.json"), path("b.html")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(path("bad.json") + ":4:1: error: not JSON"), std::string::npos) << r.err;
  r = ndcomp(fmt::format("{} --compensation '{}' -o '{}'", args, path("other.json"), path("b.html")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not the summary of ndcomp compensate"), std::string::npos) << r.err;
  // Nested without bound (a stack overflow once), or of the wrong types: refused before the work.
  write("deep.json", std::string(200000, '[') + std::string(200000, ']'));
  r = ndcomp(fmt::format("{} --compensation '{}' -o '{}'", args, path("deep.json"), path("b.html")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, path("deep.json") + ":1:65: error: JSON nested deeper than 64 levels\n");
  write("types.json", R"({"points": 1, "inserted": 0, "best": 0, "iterations": [{"nd_max_mm": null}]})");
  r = ndcomp(fmt::format("{} --compensation '{}' -o '{}'", args, path("types.json"), path("b.html")));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, path("types.json") + ": error: iterations[0].nd_max_mm: expected a number, got null\n");
  // gnuplot missing: the reason and the remedy, no page.
  const std::string without = fmt::format("cd '{}' && NDCOMP_GNUPLOT=/nonexistent/gnuplot '{}' {} -o '{}' 2>'{}'",
                                          NDCOMP_SOURCE_DIR, NDCOMP_EXE, args, path("b.html"), path("err.txt"));
  EXPECT_EQ(WEXITSTATUS(std::system(without.c_str())), 1);
  EXPECT_NE(test::slurp(path("err.txt")).find("cannot start gnuplot ('/nonexistent/gnuplot')"), std::string::npos);
  EXPECT_FALSE(fs::exists(path("b.html")));
  // Never over an input; a full disk is an error; --png wants an existing directory (usage).
  r = ndcomp(fmt::format("{} -o '{}'", args, path("p.nc")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("would overwrite the input"), std::string::npos) << r.err;
  EXPECT_EQ(test::slurp(path("p.nc")).substr(0, 12), "G90 G21 G94\n");
  r = ndcomp(args + " -o /dev/full");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("/dev/full: error: cannot write output: No space left on device"), std::string::npos) << r.err;
  r = ndcomp(fmt::format("{} -o '{}' --png '{}'", args, path("b.html"), path("no-such-dir")));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--png: Directory does not exist"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("b.html")));
}

/// The shape of a JSON value: objects keep their keys (in order) with their values' shapes,
/// arrays the shape of their first element, anything else its type's name.
nlohmann::ordered_json shape_of(const nlohmann::ordered_json& j) {
  if (j.is_object()) {
    nlohmann::ordered_json out = nlohmann::ordered_json::object();
    for (const auto& [key, value] : j.items()) out[key] = shape_of(value);
    return out;
  }
  if (j.is_array())
    return j.empty() ? nlohmann::ordered_json::array() : nlohmann::ordered_json::array({shape_of(j[0])});
  return j.is_number() ? "number" : j.type_name();
}

TEST_F(Cli, JsonSchemasMatchTheirGoldenShapes) {
  // The README's JSON schemas, pinned: a key renamed, moved or retyped fails here. Golden files
  // in tests/data/json/; NDCOMP_UPDATE_GOLDEN=1 rewrites them (then review the diff).
  ASSERT_EQ(ndcomp(fmt::format("simulate examples/s-path.nc -o '{}'", path("t.csv"))).code, 0);
  const std::vector<std::pair<std::string, std::string>> commands{
      {"check", "check examples/s-path.nc --json"},
      {"check-bad", fmt::format("check '{}' --json", path("bad.nc"))},
      {"compensate", fmt::format("compensate examples/s-path.nc --iterations 2 -o '{}' --json", path("c.nc"))},
      {"diff", fmt::format("diff examples/s-path.nc '{}' --machine ab-table --json", path("c.nc"))},
      {"estimate",
       fmt::format("estimate '{}' --program examples/s-path.nc -o '{}' --json", path("t.csv"), path("e.csv"))},
      {"identify",
       fmt::format("identify '{}' -o '{}' --starts 1 --fit position_gain --json", path("t.csv"), path("i.toml"))}};
  write("bad.nc", "G1 X1 Y\n");
  const bool update = std::getenv("NDCOMP_UPDATE_GOLDEN") != nullptr;
  for (const auto& [name, args] : commands) {
    const RunResult r = ndcomp(args);
    ASSERT_EQ(r.code, name == "check-bad" ? 1 : 0) << args << "\n" << r.err;
    const std::string shape = shape_of(nlohmann::ordered_json::parse(r.out)).dump(2) + "\n";
    const fs::path golden = test::data_dir() / "json" / (name + ".json");
    if (update) {
      ASSERT_TRUE(write_file_atomically(golden.string(), shape));
    }
    EXPECT_EQ(shape, test::slurp(golden)) << name << ": the JSON's shape changed; see " << golden;
  }
}

TEST_F(Cli, ReportFromMeasuredTraces) {
  // A trace in place of a prediction: here the prediction's own trace, so the page's figures are
  // the predicted page's (the trace rounds the tool tips to 1 nm).
  write("p.nc", "G90 G21 G94\nG0 X0 Y0 Z0 A0 B0\nG1 X20 Y5 A5 F2000\nG1 X40 Y0 B5\nG1 X60 Y10 A0\nM30\n");
  ASSERT_EQ(ndcomp(fmt::format("simulate '{}' -o '{}'", path("p.nc"), path("t.csv"))).code, 0);
  const std::string args = fmt::format("report --original '{0}' --compensated '{0}'", path("p.nc"));
  ASSERT_EQ(ndcomp(fmt::format("{} -o '{}'", args, path("predicted.html"))).code, 0);
  RunResult r = ndcomp(fmt::format("{} --original-trace '{}' --compensated-trace '{}' -o '{}'", args, path("t.csv"),
                                   path("t.csv"), path("measured.html")));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string predicted = test::slurp(path("predicted.html")), measured = test::slurp(path("measured.html"));
  EXPECT_NE(measured.find(fmt::format("Original: measured: {0}; compensated: measured: {0}", path("t.csv"))),
            std::string::npos);
  EXPECT_NE(predicted.find("Original: predicted on ab-table"), std::string::npos);
  auto figure = [](const std::string& page, const std::string& row) {
    const std::size_t at = page.find("<th>" + row + "</th><td>");
    EXPECT_NE(at, std::string::npos) << row;
    return std::stod(page.substr(at + row.size() + 13));
  };
  for (const char* row : {"ND error MAX", "ND error RMS", "classical error MAX", "orientation error MAX"}) {
    EXPECT_NEAR(figure(measured, row), figure(predicted, row), 0.011) << row;
    EXPECT_GT(figure(measured, row), 0.0) << row;
  }
  // The tool-tip columns alone: the errors still, the following errors not.
  write("tips.csv",
        columns_of(test::slurp(path("t.csv")), {"t", "block", "rapid", "x_cmd", "y_cmd", "z_cmd", "i_cmd", "j_cmd",
                                                "k_cmd", "x_act", "y_act", "z_act", "i_act", "j_act", "k_act"}));
  r = ndcomp(fmt::format("{} --compensated-trace '{}' -o '{}'", args, path("tips.csv"), path("tips.html")));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string tips = test::slurp(path("tips.html"));
  EXPECT_NE(tips.find("no axis columns in the trace"), std::string::npos);
  EXPECT_NEAR(figure(tips, "ND error MAX"), figure(predicted, "ND error MAX"), 0.011);
  // A trace with neither: file:line:column, exit 1, no page.
  write("bad.csv", columns_of(test::slurp(path("t.csv")), {"t", "block", "X_cmd", "X_act"}));
  r = ndcomp(fmt::format("{} --original-trace '{}' -o '{}'", args, path("bad.csv"), path("bad.html")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(path("bad.csv") + ":1:1: error: no tool-tip columns"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("bad.html")));
}

TEST_F(Cli, CompensateWritesTheCorrectedProgramAndItsFigures) {
  const std::string args =
      fmt::format("compensate examples/s-path.nc --iterations 3 -o '{}' --summary '{}'", path("c.nc"), path("c.json"));
  RunResult r = ndcomp(args);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("  <- written"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(test::slurp(path("c.json")));
  ASSERT_EQ(j["iterations"].size(), 4u);
  // The schema the README documents, key for key, in order.
  auto keys = [](const nlohmann::ordered_json& o) {
    std::string out;
    for (const auto& [key, value] : o.items()) out += key + " ";
    return out;
  };
  const auto ordered = nlohmann::ordered_json::parse(test::slurp(path("c.json")));
  EXPECT_EQ(keys(ordered), "program machine objective points inserted best unchanged stopped iterations ");
  EXPECT_EQ(ordered["stopped"], "iterations");  // 3 made, 1e-4 mm not reached
  EXPECT_EQ(keys(ordered["iterations"][0]),
            "nd_max_mm nd_rms_mm classic_max_mm classic_rms_mm orient_max_deg orient_rms_deg "
            "form_error_mm placement_mm placement_deg worse largest_correction_mm "
            "largest_turn_deg capped at_limit inserted not_predicted ");
  const std::size_t best = j["best"];
  EXPECT_LT(j["iterations"][best]["nd_max_mm"].get<double>(), 0.5 * j["iterations"][0]["nd_max_mm"].get<double>());
  // The corrected program: the header comment, then the original blocks with coordinates changed.
  const auto a = lines_of(test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "examples/s-path.nc"));
  auto b = lines_of(test::slurp(path("c.nc")));
  EXPECT_EQ(b[1].substr(0, 26), "(ndcomp 0.1.0 compensate: ");
  b.erase(b.begin() + 1);
  // Inserted blocks are marked, moves written like their blocks, and as many as the summary says.
  const std::size_t inserted = j["inserted"];
  EXPECT_GT(inserted, 0u);
  std::size_t marked = 0;
  for (auto it = b.begin(); it != b.end();) {
    if (it->find("(ndcomp: inserted)") == std::string::npos) {
      ++it;
      continue;
    }
    EXPECT_TRUE(it->rfind("G01 X", 0) == 0 || it->rfind("G94 G01 X", 0) == 0) << *it;  // like its block
    ++marked;
    it = b.erase(it);
  }
  EXPECT_EQ(marked, inserted);
  ASSERT_EQ(b.size(), a.size());
  std::size_t changed = 0;
  for (std::size_t k = 1; k < a.size(); ++k) {
    if (a[k] == b[k]) continue;
    ++changed;
    EXPECT_TRUE(a[k].find("G01 ") != std::string::npos || a[k].find("G00 ") != std::string::npos) << a[k];
  }
  EXPECT_GT(changed, 300u);
  // Estimated as a user would: the corrected program predicted and measured against the original.
  ASSERT_EQ(ndcomp(fmt::format("simulate '{}' -o '{}'", path("c.nc"), path("t.csv"))).code, 0);
  r = ndcomp(fmt::format("estimate '{}' --program examples/s-path.nc --final -o '{}' --summary '{}'", path("t.csv"),
                         path("e.csv"), path("e.json")));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto e = nlohmann::json::parse(test::slurp(path("e.json")));
  EXPECT_NEAR(e["nd_mm"]["max"].get<double>(), j["iterations"][best]["nd_max_mm"].get<double>(), 1e-3);
  // Same input, same bytes; never over the input.
  const std::string first = test::slurp(path("c.nc"));
  ASSERT_EQ(ndcomp(args).code, 0);
  EXPECT_EQ(test::slurp(path("c.nc")), first);
  write("p.nc", test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "examples/s-path.nc"));
  r = ndcomp(fmt::format("compensate '{}' --iterations 1 -o '{}'", path("p.nc"), path("p.nc")));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(test::slurp(path("p.nc")), test::slurp(fs::path(NDCOMP_SOURCE_DIR) / "examples/s-path.nc"));
  // A program in inch and increments is written back in inch and increments.
  write("inch.nc", "G20 G91\nG01 X1 F10\nG01 X1\n");
  r = ndcomp(fmt::format("compensate '{}' -o '{}'", path("inch.nc"), path("out.nc")));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(test::slurp(path("out.nc")).rfind("G20 G91\n", 0), 0u);
}

TEST_F(Cli, CompensateExpandCorrectsEachRunOfALoopOnItsOwn) {
  // One G1 block run 111 times (an o-word loop over a 36-gon, three passes): as programmed it
  // has one text, so nothing can be corrected; written out straight every run is a block of
  // its own. The program written out moves exactly as the original (same prediction at
  // iteration 0), the written program holds no o-word, and its header says what was expanded.
  write("loop.ngc",
        "G21 G90 G94 G17\nG0 X20 Y0 Z5\nG1 Z-1 F600\n#1 = 0\no100 while [#1 LT 3]\n  #2 = 0\n"
        "  o101 while [#2 LE 36]\n    G1 X[20 * COS[#2 * 10]] Y[20 * SIN[#2 * 10]] Z[-1 - #1] F3000\n"
        "    #2 = [#2 + 1]\n  o101 endwhile\n  #1 = [#1 + 1]\no100 endwhile\nG0 Z5\nM30\n");
  auto run = [&](const std::string& extra, const std::string& name) {
    const RunResult r = ndcomp(fmt::format("compensate '{}' {} -q -o '{}' --summary '{}'", path("loop.ngc"), extra,
                                           path(name + ".ngc"), path(name + ".json")));
    EXPECT_EQ(r.code, 0) << r.err;
    return nlohmann::json::parse(test::slurp(path(name + ".json")));
  };
  const auto as_programmed = run("", "plain");
  const auto expanded = run("--expand", "straight");
  EXPECT_EQ(as_programmed["best"], 0);  // nothing it may change helps
  EXPECT_EQ(test::slurp(path("plain.ngc")), test::slurp(path("loop.ngc")));
  EXPECT_EQ(expanded["iterations"][0]["nd_max_mm"], as_programmed["iterations"][0]["nd_max_mm"]);
  const std::size_t best = expanded["best"];
  ASSERT_GT(best, 0u);
  EXPECT_GT(expanded["points"].get<int>(), 100);
  for (const char* measure : {"nd_max_mm", "nd_rms_mm", "classic_max_mm", "classic_rms_mm"}) {
    EXPECT_LT(expanded["iterations"][best][measure].get<double>(), expanded["iterations"][0][measure].get<double>())
        << measure;
  }
  const std::string text = test::slurp(path("straight.ngc"));
  EXPECT_EQ(text.find("o10"), std::string::npos);
  EXPECT_NE(text.find("(written out straight by --expand: 116 blocks from 14 lines, 232 control lines, calls and "
                      "returns run; lines 6, 8-9, 11 ran up to 111 times)"),
            std::string::npos)
      << text;
  // A program without a loop or a call is corrected as it is, and says so.
  write("flat.nc", "G21 G90 G94\nG0 X0 Y0 Z5\nG1 Z-1 F600\nG1 X20 F3000\nG1 Y20\nM30\n");
  const RunResult r = ndcomp(fmt::format("compensate '{}' --expand -q -o '{}'", path("flat.nc"), path("flat.out.nc")));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("--expand: no loop or call ran; the program is corrected as it is"), std::string::npos) << r.err;
}

TEST_F(Cli, EstimateRefusesBadTracesWithoutWritingAnything) {
  struct Case {
    std::string name, text;
    int code;
    std::string message;
  };
  const std::string head = "t,x_cmd,y_cmd,z_cmd,i_cmd,j_cmd,k_cmd,x_act,y_act,z_act,i_act,j_act,k_act\n";
  const std::string row0 = "0,0,0,0,0,0,1,0,0,0,0,0,1\n", row1 = "0.001,1,0,0,0,0,1,1,0,0,0,0,1\n";
  for (const Case& c : {
           Case{"nocols.csv", "t,q\n0,1\n0.001,2\n", 1,
                "nocols.csv:1:1: error: no tool-tip columns x_act .. k_act, and the axis columns of machine "
                "ab-table are incomplete: missing X_act Y_act Z_act A_act B_act"},
           Case{"partial.csv", "t,x_act,y_act,z_act\n0,0,0,0\n0.001,1,0,0\n", 1,
                "partial.csv:1:1: error: the tool-tip columns x_act y_act z_act i_act j_act k_act come together; 3 of "
                "the 6 are present"},
           Case{"nan.csv", head + row0 + "0.001,nan,0,0,0,0,1,1,0,0,0,0,1\n", 1, "nan.csv:3:"},
           Case{"one.csv", head + row0, 1, "one.csv: error: 1 row of samples, at least 2 needed"},
           Case{"time.csv", head + row1 + row0, 1,
                "time.csv:3: error: time 0 s does not increase (previous row: 0.001 s)"},
           Case{"unit.csv", head + row0 + "0.001,1,0,0,0,0,1,1,0,0,0.1,0,0.98\n", 1,
                "unit.csv:3: error: the tool axis (i_act, j_act, k_act) = (0.1, 0, 0.98) is not a unit vector: its "
                "length is 0.985089"},
           // A machine that stood still while it logged (it was measured as ND 0, or as 100 mm).
           Case{"still.csv", head + row0 + "0.001,0,0,0,0,0,1,0.0005,0,0,0,0,1\n" + "0.002,0,0,0,0,0,1,0,0,0,0,0,1\n",
                1,
                "still.csv: error: the actual tool tip does not move in the trace's 3 samples (all within 0.001 mm of "
                "the first): no path to measure"},
       }) {
    write(c.name, c.text);
    const RunResult r =
        ndcomp(fmt::format("estimate '{}' -o '{}' --summary '{}'", path(c.name), path("out.csv"), path("out.json")));
    EXPECT_EQ(r.code, c.code) << c.name << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.name << "\n" << r.err;
    EXPECT_FALSE(fs::exists(path("out.csv"))) << c.name;
    EXPECT_FALSE(fs::exists(path("out.json"))) << c.name;
  }
  // The report measures a trace as estimate does.
  RunResult still = ndcomp(fmt::format("report --original {0} --compensated {0} --original-trace '{1}' -q -o '{2}'",
                                       kExample, path("still.csv"), path("r.html")));
  EXPECT_EQ(still.code, 1);
  EXPECT_NE(still.err.find("still.csv: error: the actual tool tip does not move"), std::string::npos) << still.err;
  EXPECT_FALSE(fs::exists(path("r.html")));
  // A program without feed moves measures nothing; the output never overwrites the trace.
  write("good.csv", head + row0 + row1);
  write("rapid.nc", "G21 G90\nG00 X10\n");
  RunResult r =
      ndcomp(fmt::format("estimate '{}' --program '{}' -o '{}'", path("good.csv"), path("rapid.nc"), path("out.csv")));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("rapid.nc: error: the program has no feed moves"), std::string::npos) << r.err;
  r = ndcomp(fmt::format("estimate '{}' -o '{}'", path("good.csv"), path("good.csv")));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(test::slurp(path("good.csv")), head + row0 + row1);
}

}  // namespace
}  // namespace ndcomp
