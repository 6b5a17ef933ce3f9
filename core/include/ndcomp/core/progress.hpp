#pragma once
/// The progress bar of a long run on stderr (DESIGN.md): shown only when stderr is a terminal
/// and the run is not quiet, redrawn at most five times a second, erased when the run ends, so
/// that logs and pipes never see it.

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>

namespace ndcomp {

/// The text of the bar: `done` of `total` `unit` after `elapsed_s`, with the rate and, at that
/// rate, the time left (both left out until something is done).
std::string progress_text(std::size_t done, std::size_t total, std::string_view unit, double elapsed_s);

class Progress {
 public:
  Progress(std::string label, bool quiet);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// The bar of `done` of `total` `unit`, if due.
  void update(std::size_t done, std::size_t total, std::string_view unit);
  /// A step of the run without a count, shown as it begins: "predicting the original program".
  void phase(std::string_view what);

 private:
  void draw(std::string_view text);
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), next_{};
};

}  // namespace ndcomp
