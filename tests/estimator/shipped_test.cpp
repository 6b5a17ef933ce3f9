// The estimator on the shipped test pieces as the predictor moves them: the paper's estimation
// accuracy (P_a + e on M(tau) C, nd against an independent recomputation) and the size of the
// uncompensated errors.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "brute_force.hpp"
#include "ndcomp/estimator/estimate.hpp"
#include "shipped_piece.hpp"

namespace ndcomp::est {
namespace {

struct Measured {
  double nd_max = 0, nd_rms = 0, classic_max = 0, xi = 0, final_xi = 0;
  double nd_discrepancy = 0, off_curve = 0;  ///< the estimation accuracy
};

Measured measure(const char* name) {
  const ShippedPiece piece = shipped_piece(name);
  const ToolSamples& s = piece.samples;
  const pred::ProgrammedPath& programmed = piece.programmed;
  const IdealPath ideal(programmed.tips, programmed.axes, {}, programmed.breaks);
  const Estimate e = estimate(ideal, s);
  Measured out;
  out.xi = e.xi;
  EstimateOptions whole;
  whole.final_only = true;
  out.final_xi = estimate(ideal, s, whole).xi;
  const ErrorStats st = error_stats(e.samples);
  out.nd_max = st.nd.max;
  out.nd_rms = st.nd.rms;
  out.classic_max = st.classic.max;
  for (std::size_t k = 0; k < s.actual.size(); k += 97) {
    const SampleError& x = e.samples[k];
    out.nd_discrepancy = std::max(out.nd_discrepancy, std::fabs(x.nd - brute_distance(ideal, x.m, s.actual[k])));
    out.off_curve = std::max(out.off_curve, brute_distance(ideal, x.m, s.actual[k] + x.e));
  }
  fmt::print("[ shipped  ] {}: {} samples, ND MAX {:.4f} RMS {:.4f} mm, classical MAX {:.4f} mm, 2 xi {:.4f} mm; "
             "P_a + e off M C {:.1e} mm, nd vs recomputed {:.1e} mm\n",
             name, s.actual.size(), out.nd_max, out.nd_rms, out.classic_max, 2 * out.xi, out.off_curve,
             out.nd_discrepancy);
  return out;
}

TEST(Shipped, EstimationAccuracyOnTheSPathAndTheButterfly) {
  for (const char* name : {"s-path", "butterfly"}) {
    const Measured m = measure(name);
    // The paper: P_a + e within 1 um (S) and 0.4 um (B) of the ideal path; ours is exact.
    EXPECT_LT(m.off_curve, 1e-8) << name;
    EXPECT_LT(m.nd_discrepancy, 1e-8) << name;
    // nd at tau never exceeds xi(tau) <= xi, and the zone is no worse than the untransformed path.
    EXPECT_LE(m.nd_max, m.xi + 1e-9) << name;
    EXPECT_LE(m.xi, m.classic_max + 1e-9) << name;
    // The streamed zone ends where the whole path's, solved at once, is.
    EXPECT_NEAR(m.xi, m.final_xi, 1e-6 * m.final_xi) << name;
    // Uncompensated errors of the shipped machine of the order of the paper's Table 2 (0.18 and
    // 0.26 mm MAX on its platform).
    EXPECT_GT(m.nd_max, 0.1) << name;
    EXPECT_LT(m.nd_max, 0.4) << name;
  }
}

}  // namespace
}  // namespace ndcomp::est
