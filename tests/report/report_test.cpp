// The report's pieces: its worst places, its plots as gnuplot renders them, the page.
#include "ndcomp/report/report.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <regex>
#include <set>

#include "ndcomp/compensator/compensate.hpp"
#include "ndcomp/predictor/path.hpp"
#include "test_support.hpp"

namespace ndcomp {
namespace {

/// The S-path on the shipped machine, and its compensation after one iteration, as the
/// report command puts them together (once for every test: the predictions take a while).
struct Shipped {
  kin::Machine machine = *kin::load_machine("ab-table").machine;
  test::Resolved original, compensated;
  comp::Compensation compensation;
  std::unique_ptr<est::IdealPath> ideal;
  std::unique_ptr<report::Run> before, after;
  emit::DiffResult diff;

  Shipped() {
    original =
        test::run(test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples/s-path.nc"), {}, "s-<path>&.nc");
    comp::CompensateOptions o;
    o.max_iterations = 1;
    compensation = *comp::compensate(original.parsed.program, original.tp(), machine, o);
    compensated = test::run(comp::corrected_text(original.parsed.program, compensation), {}, "c.nc");
    ideal = std::make_unique<est::IdealPath>(*comp::ideal_path(original.parsed.program, original.tp(), machine));
    before = std::make_unique<report::Run>(*report::predict(original.parsed.program, original.tp(), machine, *ideal));
    after =
        std::make_unique<report::Run>(*report::predict(compensated.parsed.program, compensated.tp(), machine, *ideal));
    diff = emit::diff(original.parsed.program, original.tp(), compensated.parsed.program, compensated.tp(),
                      report::tool_pose_of(machine));
  }
  report::Inputs inputs(nlohmann::json summary = {}) const {
    return {original.parsed.program,
            compensated.parsed.program,
            machine,
            *before,
            *after,
            diff,
            std::move(summary),
            "ndcomp test"};
  }
};

const Shipped& shipped() {
  static const Shipped s;
  return s;
}

TEST(Report, WorstPlacesAreThePeaksLargestFirstAndApart) {
  report::Run r;
  // 200 samples: a broad peak of 5 um at 50 (its shoulders higher than the peak at 150), a
  // sharp one of 3 um at 150, 1 nm elsewhere; lines 1000 + k.
  for (std::size_t k = 0; k < 200; ++k) {
    est::SampleError e;
    const double d50 = static_cast<double>(k) - 50, d150 = static_cast<double>(k) - 150;
    e.nd = std::max(0.005 - 1e-5 * d50 * d50, 0.0) + (d150 == 0 ? 0.003 : 0.0);
    e.nd = std::max(e.nd, 1e-6);
    r.measured.estimate.samples.push_back(e);
    r.line.push_back(static_cast<std::uint32_t>(1000 + k));
  }
  const auto places = report::worst_places(r, 3);
  ASSERT_EQ(places.size(), 3u);
  EXPECT_EQ(places[0].sample, 50u);
  EXPECT_EQ(places[0].line, 1050u);
  EXPECT_EQ(places[0].nd_mm, 0.005);
  // The next largest samples are the broad peak's shoulders (40 is 4 um, 30 is 1 um): not peaks.
  EXPECT_EQ(places[1].sample, 150u);
  EXPECT_EQ(places[1].nd_mm, 0.003);
  // The rest is flat at 1 nm: any of it is as large as its window, the first one left.
  EXPECT_EQ(places[2].sample, 0u);
  EXPECT_TRUE(report::worst_places(report::Run{}, 3).empty());
}

TEST(Report, PredictionsAreMeasuredAsTheCompensatorMeasures) {
  const Shipped& s = shipped();
  // The compensated program's figures are those the compensator reported for what it wrote.
  const comp::Iteration& written = s.compensation.iterations[s.compensation.best];
  EXPECT_NEAR(s.after->measured.figures.nd_max, written.nd_max, 1e-4);
  EXPECT_NEAR(s.before->measured.figures.nd_max, s.compensation.iterations[0].nd_max, 1e-12);
  EXPECT_EQ(s.before->t.size(), s.before->measured.estimate.samples.size());
  // Each sample's place along the programmed path: from 0 to the path's length (its tool tips'
  // polyline, summed here), in step with the tool (both programs alike, whatever their times);
  // within 0.1 mm at the ends: the foot is that of the sample under the best-fit placement,
  // which moves the original's path by up to 0.2 mm (measured: 0.038 mm short at the end).
  const auto path = pred::build_path(s.original.parsed.program, s.original.tp(), s.machine);
  const pred::ProgrammedPath programmed = pred::programmed_path(s.machine, *path);
  double length = 0;
  for (std::size_t i = 1; i < programmed.tips.size(); ++i) {
    if (!std::binary_search(programmed.breaks.begin(), programmed.breaks.end(), i))
      length += (programmed.tips[i] - programmed.tips[i - 1]).norm();
  }
  for (const report::Run* r : {s.before.get(), s.after.get()}) {
    ASSERT_EQ(r->along.size(), r->t.size());
    EXPECT_LT(r->along.front(), 0.1);
    EXPECT_NEAR(r->along.back(), length, 0.1);
    double back = 0;  // the farthest a sample's place falls behind the one before
    for (std::size_t k = 1; k < r->along.size(); ++k) back = std::max(back, r->along[k - 1] - r->along[k]);
    EXPECT_LT(back, 0.01);
  }
  EXPECT_EQ(s.after->following.size(), s.after->measured.estimate.samples.size());
}

TEST(Report, EveryPlotRendersAsSvgAndPng) {
  const Shipped& s = shipped();
  nlohmann::json summary{{"best", 1},
                         {"iterations",
                          {{{"nd_max_mm", 0.2},
                            {"nd_rms_mm", 0.1},
                            {"classic_max_mm", 0.5},
                            {"form_error_mm", 0.4},
                            {"not_predicted", nullptr}},
                           {{"nd_max_mm", 0.01},
                            {"nd_rms_mm", 0.005},
                            {"classic_max_mm", 0.3},
                            {"form_error_mm", 0.02},
                            {"not_predicted", nullptr}}}}};
  std::vector<std::string> ids;
  for (const report::Plot& p : report::plots(s.inputs(summary))) {
    ids.push_back(p.id);
    const auto svg = report::render(p, report::Format::kSvg);
    ASSERT_TRUE(svg) << svg.error();
    EXPECT_NE(svg->find("<svg"), std::string::npos) << p.id;
    EXPECT_GT(std::count(svg->begin(), svg->end(), '\n'), 100) << p.id;
    const auto png = report::render(p, report::Format::kPng);
    ASSERT_TRUE(png) << png.error();
    EXPECT_EQ(png->substr(0, 8), "\x89PNG\r\n\x1a\n") << p.id;
  }
  EXPECT_EQ(ids,
            (std::vector<std::string>{"errors", "overlay", "chromatogram", "convergence", "following", "corrections"}));
  // A long summary is plotted with gnuplot's own tics (one per iteration took minutes over
  // 100,000 iterations).
  nlohmann::json many = summary;
  for (int k = 0; k < 10000; ++k) many["iterations"].push_back(summary["iterations"][1]);
  for (const report::Plot& p : report::plots(s.inputs(many))) {
    if (p.id != std::string("convergence")) continue;
    EXPECT_EQ(p.script.find("set xtics 1\n"), std::string::npos);
    EXPECT_TRUE(report::render(p, report::Format::kSvg));
  }
  // Without the compensation's summary there is no convergence to show.
  ids.clear();
  for (const report::Plot& p : report::plots(s.inputs())) ids.push_back(p.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"errors", "overlay", "chromatogram", "following", "corrections"}));
}

TEST(Report, GnuplotMissingOrFailingIsAClearError) {
  const report::Plot bad{"bad", "", "plot $nothing_here with lines\n", 300, 200};
  const auto failed = report::render(bad, report::Format::kSvg);
  ASSERT_FALSE(failed);
  EXPECT_NE(failed.error().find("gnuplot ('gnuplot') failed on plot 'bad'"), std::string::npos) << failed.error();
  EXPECT_NE(failed.error().find("nothing_here"), std::string::npos) << failed.error();  // gnuplot's own message
  ::setenv("NDCOMP_GNUPLOT", "/nonexistent/gnuplot", 1);
  const auto missing = report::render(bad, report::Format::kSvg);
  ::unsetenv("NDCOMP_GNUPLOT");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("cannot start gnuplot ('/nonexistent/gnuplot')"), std::string::npos)
      << missing.error();
  EXPECT_NE(missing.error().find("gnuplot-nox"), std::string::npos);
}

TEST(Report, ThePageStandsAloneAndItsLinksLead) {
  const Shipped& s = shipped();
  const report::Inputs in = s.inputs();
  const std::vector<report::Plot> plots = report::plots(in);
  // Each plot as gnuplot's SVG begins.
  const std::vector<std::string> svgs(
      plots.size(),
      "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
      "xmlns:xlink=\"http://www.w3.org/1999/xlink\"><use xlink:href='#gpPt1'/></svg>\n");
  const std::string page = report::html(in, plots, svgs);
  EXPECT_EQ(page.find("http"), std::string::npos);
  EXPECT_EQ(page.find("<?xml"), std::string::npos);
  EXPECT_NE(page.find("xlink:href='#errors-pt1'"), std::string::npos);  // each plot's own ids
  // The file name is escaped wherever it appears.
  EXPECT_EQ(page.find("s-<path>&.nc"), std::string::npos);
  EXPECT_NE(page.find("s-&lt;path&gt;&amp;.nc"), std::string::npos);
  for (const report::Plot& p : plots) EXPECT_NE(page.find(fmt::format("id=\"plot-{}\"", p.id)), std::string::npos);
  EXPECT_NE(page.find("id=\"no-convergence\""), std::string::npos);
  // Every link leads to a line of a program excerpt, and the worst lines are marked there.
  const std::regex link("href=\"#((original|compensated)-L([0-9]+))\"");
  std::size_t links = 0;
  for (auto it = std::sregex_iterator(page.begin(), page.end(), link); it != std::sregex_iterator(); ++it, ++links) {
    EXPECT_NE(page.find(fmt::format("<span id=\"{}\" class=\"worst\">", (*it)[1].str())), std::string::npos)
        << (*it)[1];
  }
  EXPECT_EQ(links, 2 * report::kWorstPlaces);
  // The summary's figures are the runs'.
  EXPECT_NE(page.find(fmt::format("<th>ND error MAX</th><td>{:.2f}</td><td>{:.2f}</td>",
                                  1e3 * s.before->measured.figures.nd_max, 1e3 * s.after->measured.figures.nd_max)),
            std::string::npos);
}

TEST(Report, TheVerdictAndEveryWorseFigureSayWhatGotWorse) {
  const Shipped& s = shipped();
  const auto page_with = [&](const report::Run& after) {
    const report::Inputs in{s.original.parsed.program,
                            s.compensated.parsed.program,
                            s.machine,
                            *s.before,
                            after,
                            s.diff,
                            {},
                            "ndcomp test"};
    return report::html(in, {}, {});
  };
  // Better in ND MAX, worse in classical RMS by 50 % and in orientation MAX by 0.002 deg (beyond
  // the round-off the compensator allows), the same elsewhere.
  report::Run mixed = *s.before;
  comp::Iteration& f = mixed.measured.figures;
  f.nd_max *= 0.5;
  f.classic_rms *= 1.5;
  f.orientation_max_rad += 0.002 * M_PI / 180;
  const std::string page = page_with(mixed);
  EXPECT_NE(page.find("<p class=\"verdict worse\" id=\"verdict\">The compensated program is WORSE than the "
                      "original in: classical error RMS"),
            std::string::npos);
  const std::size_t from = page.find("id=\"verdict\"");
  const std::string verdict = page.substr(from, page.find("</p>", from) - from);
  EXPECT_NE(verdict.find("orientation error MAX"), std::string::npos) << verdict;
  EXPECT_EQ(verdict.find("ND error"), std::string::npos) << verdict;
  EXPECT_NE(page.find("<tr class=\"worse\"><th>classical error RMS</th>"), std::string::npos);
  EXPECT_NE(page.find("<tr class=\"worse\"><th>orientation error MAX</th>"), std::string::npos);
  EXPECT_NE(page.find("<tr class=\"better\"><th>ND error MAX</th>"), std::string::npos);
  EXPECT_NE(page.find("<tr class=\"same\"><th>ND error RMS</th>"), std::string::npos);
  // Within round-off (0.5 um on a MAX) it is no worse; the unchanged program is worse in nothing.
  report::Run close = *s.before;
  close.measured.figures.classic_max += 0.0005;
  EXPECT_NE(page_with(close).find("worse than the original in no measure"), std::string::npos);
  EXPECT_NE(page_with(*s.before).find("worse than the original in no measure"), std::string::npos);
  // The placement of the best fit is shown for both.
  EXPECT_NE(page.find("<th>placement of the best fit</th>"), std::string::npos);
}

TEST(Report, DiffPairsEveryCorrectedBlockWithItsOriginal) {
  // A corrected block is the same block with other numbers (and words it lacked), an inserted
  // one is marked: diff pairs them so, removes nothing, and no block it pairs moves the tool tip
  // farther than the compensator moved any point (4 decimals written: within 1e-4 mm); on the
  // S-path, whose largest correction is a block's end, as far.
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  for (const char* name : {"s-path", "five_axis_demo"}) {
    SCOPED_TRACE(name);
    const test::Resolved original =
        test::run(test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / (std::string(name) + ".nc")));
    ASSERT_TRUE(original.ok()) << original.messages();
    comp::CompensateOptions o;
    o.max_iterations = 3;
    const auto c = comp::compensate(original.parsed.program, original.tp(), m, o);
    ASSERT_TRUE(c) << c.error();
    const test::Resolved corrected = test::run(comp::corrected_text(original.parsed.program, *c));
    ASSERT_TRUE(corrected.ok()) << corrected.messages();
    const emit::DiffResult d = emit::diff(original.parsed.program, original.tp(), corrected.parsed.program,
                                          corrected.tp(), report::tool_pose_of(m));
    const comp::Iteration& written = c->iterations[c->best];
    fmt::print(
        "[ report   ] {}: diff changed {}, inserted {}, removed {}; tip {:.6f} mm, compensate {:.6f} mm, "
        "{} points inserted\n",
        name, d.changed, d.inserted, d.removed, d.tip.max_abs, written.largest_correction_mm, written.inserted);
    EXPECT_EQ(d.removed, 0u);
    EXPECT_EQ(d.inserted, written.inserted);  // the points inserted, each its block
    // Within the words' rounding: 1e-4 mm, and 1e-4 deg of a rotary word at the tool tip's
    // 100-150 mm from the rotary axes (up to 2.6e-4 mm).
    EXPECT_LE(d.tip.max_abs, written.largest_correction_mm + 3e-4);
    if (std::string(name) == "s-path") {
      EXPECT_NEAR(d.tip.max_abs, written.largest_correction_mm, 3e-4);
    }
  }
}

}  // namespace
}  // namespace ndcomp
