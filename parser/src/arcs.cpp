// The arc of a G2/G3 block: its centre from R or the centre offsets, checked.
#include "arcs.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "codes.hpp"
#include "ndcomp/parser/geometry.hpp"
#include "resolver.hpp"

namespace ndcomp::nc::detail {

std::variant<Arc, ArcRefusal> arc_of(const ArcWords& w) {
  const PlaneAxes pa = plane_axes(w.plane);
  const int a1 = pa.first, a2 = pa.second, an = pa.normal;
  const std::string motion = g_name(w.clockwise ? 20 : 30);
  const double s1 = w.start[a1], s2 = w.start[a2];
  const double e1 = w.end[a1], e2 = w.end[a2];
  double c1, c2;
  if (w.radius) {
    const double r = *w.radius;
    if (std::fabs(r) > kLargestRadiusMm) {  // a line, or a circle of 6e63 mm
      return ArcRefusal{true, fmt::format("R{:g} mm is larger than any machine's arc (at most {:g} mm); "
                                          "program a line",
                                          std::fabs(r), kLargestRadiusMm)};
    }
    const double d1 = e1 - s1, d2 = e2 - s2;
    const double chord = std::hypot(d1, d2);
    if (chord < 1e-9) return ArcRefusal{true, "R arc with end point equal to start: a full circle needs I J K"};
    const double half = chord / 2;
    if (half > std::fabs(r) + std::max(w.tolerance_mm, w.tolerance_rel * std::fabs(r))) {
      return ArcRefusal{true, fmt::format("R{:.4f} mm is less than half the chord {:.4f} mm", std::fabs(r), half)};
    }
    const double h = std::sqrt(std::max(0.0, r * r - half * half));
    const double side = (w.clockwise ? -1.0 : 1.0) * (r > 0 ? 1.0 : -1.0);
    c1 = s1 + d1 / 2 - side * h * d2 / chord;
    c2 = s2 + d2 / 2 + side * h * d1 / chord;
  } else {
    c1 = (w.absolute_centre ? 0.0 : s1) + w.offset1;
    c2 = (w.absolute_centre ? 0.0 : s2) + w.offset2;
  }
  Arc a;
  a.start_radius_mm = std::hypot(s1 - c1, s2 - c2);
  a.end_radius_mm = std::hypot(e1 - c1, e2 - c2);
  const double tol = std::max(w.tolerance_mm,  // relative to the larger radius, as LinuxCNC
                              w.tolerance_rel * std::max(a.start_radius_mm, a.end_radius_mm));
  if (a.start_radius_mm < 1e-9) return ArcRefusal{false, "arc with zero radius"};
  if (std::fabs(a.end_radius_mm - a.start_radius_mm) > tol) {
    return ArcRefusal{false, fmt::format("{} end radius {:.4f} mm differs from start {:.4f} mm (tol {:.4f} mm)", motion,
                                         a.end_radius_mm, a.start_radius_mm, tol)};
  }
  a.center[a1] = c1;
  a.center[a2] = c2;
  a.center[an] = w.start[an];
  return a;
}

const char* plane_name(Plane plane) {
  return plane == Plane::kXY ? "G17 XY" : plane == Plane::kZX ? "G18 ZX" : "G19 YZ";
}

Arc Resolver::arc(const AxisVector& target) {
  const PlaneAxes pa = plane_axes(modal_.plane);
  const char l1 = "IJK"[pa.first], l2 = "IJK"[pa.second];  // centre offset letters of the in-plane axes
  const char normal_letter = "IJK"[pa.normal];
  int turns = 1;
  if (w_.has('P')) {
    use('P');
    turns = static_cast<int>(whole('P', 1, 10000, "arc turn count"));
  }
  ArcWords words;
  words.plane = modal_.plane;
  words.clockwise = modal_.motion == 20;
  words.start = pos_;
  words.end = target;
  words.absolute_centre = modal_.absolute_ijk;
  words.tolerance_mm = arc_tolerance_mm();
  words.tolerance_rel = o_.arc_radius_tolerance_rel;
  if (w_.has('R')) {
    use('R');
    if (w_.has(l1) || w_.has(l2)) throw BlockError{w_.at('R'), "arc with both R and a centre offset"};
    words.radius = w_['R'] * unit_scale();
  } else if (!w_.has(l1) && !w_.has(l2)) {
    throw BlockError{motion_offset(), fmt::format("{} in the {} plane needs {} {} or R", g_name(modal_.motion),
                                                  plane_name(modal_.plane), l1, l2)};
  } else {
    words.offset1 = w_.has(l1) ? ijk(l1) : 0.0;
    words.offset2 = w_.has(l2) ? ijk(l2) : 0.0;
  }
  use(l1), use(l2);
  if (w_.has(normal_letter)) {
    throw BlockError{w_.at(normal_letter),
                     fmt::format("{} is not a centre offset in the {} plane", normal_letter, plane_name(modal_.plane))};
  }
  auto made = arc_of(words);
  if (const ArcRefusal* refusal = std::get_if<ArcRefusal>(&made)) {
    throw BlockError{refusal->at_r ? w_.at('R') : motion_offset(), refusal->message};
  }
  Arc a = std::get<Arc>(made);
  a.turns = turns;
  return a;
}

}  // namespace ndcomp::nc::detail
