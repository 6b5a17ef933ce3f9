#pragma once
/// `Expected<T>`: a value or an error, for functions that can fail because of their data
/// (std::expected once ndcomp moves to C++23).

#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "ndcomp/core/diagnostic.hpp"

namespace ndcomp {

/// Why a function could not do its work on its data: one diagnostic, located where the data
/// says (file, line, column; what is unknown left 0), and the context callers add as notes
/// instead of re-formatting the text, so that file:line:column survives on the way up.
class Error {
 public:
  /// A message in its final form: a reader's formatted diagnostics, or a failure with no place
  /// in a file (a solver, the machine's reach, a write that failed).
  Error(std::string message);                                  // NOLINT: implicit, a message is an error
  Error(const char* message) : Error(std::string(message)) {}  // NOLINT
  /// An error at a place in a file (line and column 0 where not known).
  static Error at(std::string file, SourceLocation where, std::string message);

  /// Adds context, outermost last ("while compensating iteration 3").
  Error& note(std::string context) &;
  Error&& note(std::string context) && { return std::move(note(std::move(context))); }

  /// Where, when known (its file empty otherwise).
  [[nodiscard]] const Diagnostic& diagnostic() const { return diagnostic_; }
  [[nodiscard]] const std::vector<std::string>& notes() const { return notes_; }
  /// The diagnostic in GCC form (`file:line:column: error: message`, or the message as given),
  /// then a `note: ...` line per note.
  [[nodiscard]] const std::string& text() const { return text_; }

 private:
  Error() = default;
  Diagnostic diagnostic_;
  std::vector<std::string> notes_;
  std::string text_;
};

template <typename T>
class Expected {
 public:
  Expected(T value) : data_(std::move(value)) {}      // NOLINT: implicit like std::expected
  Expected(Error error) : data_(std::move(error)) {}  // NOLINT

  [[nodiscard]] bool has_value() const { return data_.index() == 0; }
  explicit operator bool() const { return has_value(); }
  T& value() & { return std::get<0>(data_); }
  const T& value() const& { return std::get<0>(data_); }
  T&& value() && { return std::get<0>(std::move(data_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  /// Why there is no value: passed on as it is, or with a note, it keeps its place.
  [[nodiscard]] const Error& failure() const { return std::get<1>(data_); }
  /// Its text (Error::text).
  [[nodiscard]] const std::string& error() const { return failure().text(); }

 private:
  std::variant<T, Error> data_;
};

/// Done, or an error: for a step that yields nothing but can fail.
template <>
class Expected<void> {
 public:
  Expected() = default;
  Expected(Error error) : error_(std::move(error)) {}  // NOLINT

  [[nodiscard]] bool has_value() const { return !error_; }
  explicit operator bool() const { return has_value(); }
  [[nodiscard]] const Error& failure() const { return *error_; }
  [[nodiscard]] const std::string& error() const { return failure().text(); }

 private:
  std::optional<Error> error_;
};

}  // namespace ndcomp
