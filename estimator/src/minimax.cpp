// The trust-region solver is a template (minimax.hpp); its options are checked here.
#include "ndcomp/estimator/minimax.hpp"

namespace ndcomp::est {

std::optional<std::string> MinimaxOptions::invalid() const {
  if (!(certificate > 0)) return out_of_range("certificate", certificate, "> 0");
  if (!(initial_radius > 0)) return out_of_range("initial_radius", initial_radius, "> 0");
  if (!(max_radius >= initial_radius)) return out_of_range("max_radius", max_radius, ">= initial_radius");
  if (max_steps < 1) return out_of_range("max_steps", max_steps, ">= 1");
  if (!(sufficient_decrease > 0 && sufficient_decrease < 1)) {
    return out_of_range("sufficient_decrease", sufficient_decrease, "in (0, 1)");
  }
  if (!(shortest_step > 0 && shortest_step < 1)) return out_of_range("shortest_step", shortest_step, "in (0, 1)");
  return std::nullopt;
}

}  // namespace ndcomp::est
