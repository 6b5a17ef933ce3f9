// Canned cycles as LinuxCNC 2.9 runs them (Fanuc semantics where they differ, by option).
#include <fmt/format.h>

#include <algorithm>
#include <string>
#include <tuple>

#include "ndcomp/parser/geometry.hpp"
#include "resolver.hpp"

namespace ndcomp::nc::detail {

void Resolver::cancel_cycle() {
  modal_.cycle = 0;
  cycle_start_height_.reset();
  cycle_r_.reset();
  cycle_bottom_.reset();
  cycle_q_.reset();  // P stays, even over G80: LinuxCNC dwells a later cycle by it
}

void Resolver::canned_cycle(const Block& b) {
  const PlaneAxes pa = plane_axes(modal_.plane);
  const int d = pa.normal;  // the drilling axis: Z in G17, Y in G18, X in G19
  const char dl = kAxisLetters[d];
  const std::uint32_t at = g_offset(modal_.cycle) != kNone ? g_offset(modal_.cycle) : first_axis_offset();
  const std::string name = g_name(modal_.cycle);
  if (modal_.feed_mode == FeedMode::kInverseTime) {
    throw BlockError{at, fmt::format("{} cannot run under G93 inverse time", name)};
  }
  for (int i = kA; i < kAxisCount; ++i) {
    if (w_.has(kAxisLetters[i])) {
      throw BlockError{w_.at(kAxisLetters[i]), fmt::format("{} word in canned cycle {}", kAxisLetters[i], name)};
    }
  }
  use('R'), use('L'), use('P'), use('Q');
  if (w_.has('R')) cycle_r_ = linear_word('R');
  if (w_.has(dl)) cycle_bottom_ = linear_word(dl);
  if (w_.has('Q')) cycle_q_ = linear_word('Q');
  if (w_.has('P')) cycle_dwell_s_ = w_['P'];
  if (!cycle_r_) throw BlockError{at, fmt::format("{} needs R, the retract plane", name)};
  if (!cycle_bottom_) throw BlockError{at, fmt::format("{} needs {}, the hole bottom", name, dl)};
  if (modal_.feed <= 0) throw BlockError{at, fmt::format("{} with no feed rate: program F", name)};
  const bool pecks = modal_.cycle == 730 || modal_.cycle == 830;
  if (pecks && (!cycle_q_ || *cycle_q_ <= 0)) {
    throw BlockError{at, fmt::format("{} needs a positive peck depth Q", name)};
  }
  if ((modal_.cycle == 840 || modal_.cycle == 740) && modal_.plane != Plane::kXY) {
    throw BlockError{at, fmt::format("{} in {}: LinuxCNC 2.9 feeds a tap there along another axis than the "
                                     "drilling axis; tapping is supported in G17",
                                     name, plane_name(modal_.plane))};
  }
  // A tap turns one way only: cutting with the spindle the other way breaks it (LinuxCNC refuses).
  if ((modal_.cycle == 840 && spindle_ != 3) || (modal_.cycle == 740 && spindle_ != 4)) {
    throw BlockError{
        at, fmt::format("{} with the spindle not turning {} ({})", name,
                        modal_.cycle == 840 ? "clockwise" : "counterclockwise", modal_.cycle == 840 ? "M3" : "M4")};
  }
  const bool dwells = modal_.cycle == 820 || modal_.cycle == 860 || modal_.cycle == 890;
  if (dwells && (!cycle_dwell_s_ || *cycle_dwell_s_ < 0)) {
    throw BlockError{at, fmt::format("{} needs the dwell time P [s]", name)};
  }
  // Repeats are bounded: each makes moves within this one block.
  const int repeats = w_.has('L') ? static_cast<int>(whole('L', 0, 10000, "cycle repeat count")) : 1;
  // The height before the first block of this run of cycles: G98 returns to it, and a G91 R is
  // counted from it, in every later block of the run too (as LinuxCNC).
  if (!cycle_start_height_) cycle_start_height_ = pos_[d];
  const double r = modal_.incremental ? *cycle_start_height_ + *cycle_r_ : *cycle_r_;
  const double bottom = modal_.incremental ? r + *cycle_bottom_ : *cycle_bottom_;
  if (bottom > r) {
    throw BlockError{at, fmt::format("{} hole bottom {}{:.4f} mm is above the R plane {:.4f} mm", name, dl, bottom, r)};
  }
  tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << d));
  auto along = [&](double value) {
    AxisVector t = pos_;
    t[d] = value;
    return t;
  };
  if (*cycle_start_height_ < r) push_rapid(b, along(r));  // in every block of the run, as LinuxCNC
  const double clear = modal_.retract_to_r ? r : std::max(*cycle_start_height_, r);
  for (int k = 0; k < repeats; ++k) {
    // Position in the plane, rising to the clearance height in the same rapid where below it (as
    // LinuxCNC), then down to R.
    AxisVector hole = pos_;
    hole[d] = std::max(pos_[d], clear);
    for (int axis : {pa.first, pa.second}) {
      const char c = kAxisLetters[axis];
      if (!w_.has(c)) continue;
      tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << axis));
      hole[axis] = modal_.incremental ? pos_[axis] + axis_word(axis) : axis_word(axis);
    }
    if (const auto xy = polar_xy(pos_)) {
      std::tie(hole[kX], hole[kY]) = *xy;
      tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << kX) | (1u << kY));
    }
    push_rapid(b, hole);
    if (pos_[d] > r) push_rapid(b, along(r));
    drill(b, r, bottom, clear, along);
  }
}

template <typename Along>
void Resolver::drill(const Block& b, double r, double bottom, double clear, Along along) {
  // The cycles as LinuxCNC 2.9 runs them: G81 drill, G82 drill and dwell, G73 chip breaking,
  // G83 peck (out to R between pecks), G85 bore (feed out to R, then rapid), G86 bore and dwell
  // (rapid out), G89 bore, dwell, feed out to the clearance height.
  // Retraction of G73 and approach clearance of G83 (LinuxCNC: 0.010 in, = 0.254 mm).
  constexpr double kPeckClearanceMm = 0.254;
  auto feed_to = [&](double h) { push_move(b, MoveKind::kLinear, along(h)); };
  auto rapid_to = [&](double h) { push_rapid(b, along(h)); };
  switch (modal_.cycle) {
    case 730:
    case 830:
      for (double depth = r - *cycle_q_; depth > bottom; depth -= *cycle_q_) {
        feed_to(depth);
        if (modal_.cycle == 830) rapid_to(r);  // G83 clears chips at R (LinuxCNC); G73 only breaks them
        rapid_to(depth + kPeckClearanceMm);
      }
      feed_to(bottom);
      rapid_to(clear);
      return;
    case 810:
      feed_to(bottom);
      rapid_to(clear);
      return;
    case 820:
    case 860:
      feed_to(bottom);
      push_dwell(b, *cycle_dwell_s_);
      rapid_to(clear);
      return;
    case 740:
    case 840:
      // Tapping as LinuxCNC runs it: feed in, reverse the spindle, dwell (P, else 0), feed out to the
      // clearance height; the machine keeps the feed in step with the spindle.
      feed_to(bottom);
      push_dwell(b, cycle_dwell_s_.value_or(0.0));
      feed_to(clear);
      return;
    case 850:  // feed out to R, then rapid to the clearance height, of length 0 under G99 (LinuxCNC)
      feed_to(bottom);
      feed_to(r);
      rapid_to(clear);
      return;
    case 890:  // feed out all the way (LinuxCNC 2.9)
      feed_to(bottom);
      push_dwell(b, *cycle_dwell_s_);
      feed_to(clear);
      return;
    default:
      return;
  }
}

}  // namespace ndcomp::nc::detail
