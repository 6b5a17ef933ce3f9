#pragma once
/// Forward and inverse kinematics, derived from a Machine's chains.

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/kinematics/machine.hpp"

namespace ndcomp::kin {

/// Tool tip [mm] and tool axis (unit, tip -> spindle) in the workpiece frame.
struct ToolPose {
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
};

/// The rotary product of a machine's chains (Machine::rotary), computed when it is read.
RotaryProduct rotary_product(const Machine& m);

/// Machine::z_away_sign, from the tool tip's motion with Z against the tool axis at the
/// rotary axes' zero (+1 where the machine has no Z).
double z_away_sign(const Machine& m);

/// Axes -> tool pose: P_w = T_bw^-1 T_bT (0, 0, -L), axis = R_bw^T R_bT e_z.
ToolPose forward(const Machine& m, const JointVector& q);
/// The same with a tool of another length in the spindle (a tool table's) [mm].
ToolPose forward(const Machine& m, const JointVector& q, double tool_length_mm);

/// d(tip, axis)/dq: rows x y z i j k, columns X Y Z A B C [mm/mm, mm/rad, 1/mm, 1/rad]
/// (zero columns for axes the machine lacks); by automatic differentiation of the chain.
Eigen::Matrix<double, 6, kAxisCount> jacobian(const Machine& m, const JointVector& q);

/// q with its linear axes set so that the tool tip is at `tip` [mm], its rotary axes kept:
/// exact, since with the rotary axes held the tip moves affinely with the linear axes. The
/// tool `tool_length_mm` long.
JointVector with_tip(const Machine& m, JointVector q, const Eigen::Vector3d& tip, double tool_length_mm);

/// What a user can check of the chains against the machine itself.
struct Reach {
  /// The rotary axes' pose the box holds at: each at 0, or at its limit nearest 0.
  JointVector rotary_pose = JointVector::Zero();
  /// The tool tip's box over the linear axes' limits at that pose, in the workpiece frame [mm]
  /// (exact: with the rotary axes held the tip moves affinely, so the corners bound it).
  Eigen::Vector3d tip_min = Eigen::Vector3d::Zero(), tip_max = Eigen::Vector3d::Zero();
  /// The largest angle of the tool axis from the workpiece's +z over the rotary axes' limits,
  /// sampled every degree with the limits included [rad].
  double largest_tilt_rad = 0;
};
Reach reach(const Machine& m);

struct InverseOptions {
  /// A direction closer than this [rad] to a rotary axis whose turn does not change the tool
  /// axis there makes that axis undetermined: it keeps its previous value (the tool axis then
  /// off by at most this). Not smaller: the closed form's 1 - (u.p)^2 loses every digit of a
  /// tilt below about 1e-8 rad (a tool turning from vertical under RTCP swung C by 90 deg for
  /// one period at a tilt of 4e-9 rad).
  double singular_tolerance_rad = 1e-6;
  bool check_limits = true;
  /// The tool's length [mm]; NaN: the machine file's.
  double tool_length_mm = std::numeric_limits<double>::quiet_NaN();
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

struct InverseSolution {
  JointVector q = JointVector::Zero();
  bool singular = false;  ///< a rotary axis was undetermined and kept its previous value
};

/// Tool pose -> axes, the solution nearest `previous` (rotary axes taken to the turn nearest
/// their previous value: continuous through +-180 deg where unlimited). Fails with a message
/// when the tool axis is out of reach or every solution violates a limit (naming the axis,
/// the value and the limits).
Expected<InverseSolution> inverse(const Machine& m, const ToolPose& target, const JointVector& previous,
                                  const InverseOptions& options = {});

}  // namespace ndcomp::kin
