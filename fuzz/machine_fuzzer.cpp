// libFuzzer target: machine TOML text -> parse_machine; a machine that reads must also run
// forward and inverse kinematics without crashing.
#include <cstdint>
#include <string>

#include "ndcomp/kinematics/kinematics.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto r = ndcomp::kin::parse_machine("fuzz.toml", text);
  if (r.machine) {
    const ndcomp::kin::JointVector q = ndcomp::kin::JointVector::Constant(0.3);
    const auto pose = ndcomp::kin::forward(*r.machine, q);
    (void)ndcomp::kin::inverse(*r.machine, pose, q);
  }
  return 0;
}
