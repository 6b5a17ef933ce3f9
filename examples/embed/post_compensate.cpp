// The post step of a CAM pipeline through ndcomp's library: read an NC program, compensate
// it on a shipped machine (or a machine file), write the corrected program.
// Usage: post_compensate program.nc corrected.nc [machine]
#include <fstream>
#include <iostream>
#include <sstream>

#include "ndcomp/compensator/compensate.hpp"
#include "ndcomp/kinematics/machine.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/resolve.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: post_compensate program.nc corrected.nc [machine]\n";
    return 2;
  }
  std::ifstream in(argv[1], std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) {
    std::cerr << argv[1] << ": cannot read\n";
    return 1;
  }
  // Parse and resolve: diagnostics carry file:line:column.
  const ndcomp::nc::ParseResult parsed = ndcomp::nc::parse(argv[1], text.str());
  const ndcomp::nc::ResolveResult resolved = ndcomp::nc::resolve(parsed.program);
  if (!parsed.ok() || !resolved.ok()) {
    for (const auto& d : parsed.diagnostics) std::cerr << d.format() << "\n";
    for (const auto& d : resolved.diagnostics) std::cerr << d.format() << "\n";
    return 1;
  }
  const ndcomp::kin::MachineResult machine = ndcomp::kin::load_machine(argc > 3 ? argv[3] : "ab-table");
  if (!machine.machine) {
    for (const auto& d : machine.diagnostics) std::cerr << d.format() << "\n";
    return 1;
  }
  // Predict, measure, correct, repeat (8 iterations by default); then the corrected text.
  const auto c = ndcomp::comp::compensate(parsed.program, resolved.toolpath, *machine.machine);
  if (!c) {
    std::cerr << c.error() << "\n";
    return 1;
  }
  const ndcomp::comp::Iteration& before = c->iterations.front();
  const ndcomp::comp::Iteration& after = c->iterations[c->best];
  std::ofstream out(argv[2], std::ios::binary);
  out << ndcomp::comp::corrected_text(parsed.program, *c, {"corrected by post_compensate"});
  if (!out.flush()) {
    std::cerr << argv[2] << ": cannot write\n";
    return 1;
  }
  std::cout << argv[1] << ": ND MAX " << before.nd_max << " -> " << after.nd_max << " mm, " << c->points
            << " points corrected\n";
  return 0;
}
