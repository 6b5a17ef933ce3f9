#pragma once
/// Geometry of resolved moves: start points across frame changes, arc sweeps, lengths.

#include "ndcomp/parser/toolpath.hpp"

namespace ndcomp::nc {

/// Start point of move i in the work frame of move i (the previous end, carried over a
/// change of work offset or G92 between the two).
AxisVector move_start(const Toolpath& tp, std::size_t i);

/// Swept angle of an arc move [rad], positive, including extra full turns (P word).
double arc_sweep_rad(const Toolpath& tp, std::size_t i);

/// Tool-path length of move i in X Y Z [mm]: the chord of a line, the helix length of an arc.
double move_length_mm(const Toolpath& tp, std::size_t i);

/// In-plane (first, second) and normal axis of a plane, in arc direction order.
struct PlaneAxes {
  int first;
  int second;
  int normal;
};
PlaneAxes plane_axes(Plane plane);

}  // namespace ndcomp::nc
