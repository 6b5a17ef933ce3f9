#pragma once
// The arc of a G2/G3 block from its words, a pure function: the resolver gathers the words and
// checks which are there; this makes the geometry and says what is wrong with it.

#include <optional>
#include <string>
#include <variant>

#include "ndcomp/parser/toolpath.hpp"

namespace ndcomp::nc::detail {

/// An arc radius beyond any machine's travel [mm]: its centre is lost in rounding.
inline constexpr double kLargestRadiusMm = 1e6;

/// A G2/G3 block's arc as its words give it [mm, in the block's work frame].
struct ArcWords {
  Plane plane = Plane::kXY;
  bool clockwise = false;  ///< G2
  AxisVector start{}, end{};
  std::optional<double> radius;     ///< R: negative for the longer way round (more than half a turn)
  double offset1 = 0, offset2 = 0;  ///< the plane's centre words (I J in G17), 0 where not given
  bool absolute_centre = false;     ///< G90.1: those words are the centre itself, not an offset
  double tolerance_mm = 0;          ///< the radii at start and end may differ by the larger of this
  double tolerance_rel = 0;         ///< and this share of the larger radius (LinuxCNC)
};

/// Why a block's words make no arc, and whether R is to blame (else the block's motion).
struct ArcRefusal {
  bool at_r = false;
  std::string message;
};

/// The arc of those words: its centre (the coordinate normal to the plane the start's) and both
/// radii, one turn; or why there is none: an R larger than kLargestRadiusMm, an R arc that ends
/// where it starts, an R shorter than half the chord, a zero radius, radii at start and end that
/// differ by more than the tolerance.
std::variant<Arc, ArcRefusal> arc_of(const ArcWords& words);

/// "G17 XY", "G18 ZX" or "G19 YZ", for messages.
const char* plane_name(Plane plane);

}  // namespace ndcomp::nc::detail
