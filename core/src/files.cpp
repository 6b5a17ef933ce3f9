#include "ndcomp/core/files.hpp"

#include "ndcomp/core/memory.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

namespace ndcomp {
namespace {

std::string errno_text() { return std::strerror(errno); }

bool write_all(int fd, std::string_view content) {
  while (!content.empty()) {
    const ssize_t n = ::write(fd, content.data(), content.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    content.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

}  // namespace

Expected<std::string> read_file(const std::string& path) {
  if (path == "-") {
    std::ostringstream buffer;
    buffer << std::cin.rdbuf();
    return buffer.str();
  }
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return Error{fmt::format("{}: error: is a directory, not a file", path)};
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{fmt::format("{}: error: cannot open: {}", path, errno_text())};
  std::string content;
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size > 0) {
    reserve_huge(content, static_cast<std::size_t>(size));
    content.resize(static_cast<std::size_t>(size));
    in.seekg(0, std::ios::beg);
    in.read(content.data(), size);
  } else {  // a pipe or a special file: read until the end
    in.clear();
    in.seekg(0, std::ios::beg);
    content.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  if (in.bad()) return Error{fmt::format("{}: error: read failed: {}", path, errno_text())};
  return content;
}

Expected<bool> write_file_atomically(const std::string& path,
                                     std::string_view content,
                                     const WriteOptions& options) {
  namespace fs = std::filesystem;
  if (path == "-") {
    std::cout.write(content.data(), static_cast<std::streamsize>(content.size()));
    std::cout.flush();
    if (!std::cout) return Error{"<stdout>: error: write failed"};
    return true;
  }
  std::error_code ec;
  if (!options.protected_input.empty() && options.protected_input != "-" &&
      fs::exists(path, ec) && fs::equivalent(path, options.protected_input, ec) &&
      !options.allow_overwrite_input) {
    return Error{fmt::format(
        "{}: error: output would overwrite the input; choose another output or pass --in-place",
        path)};
  }
  if (fs::is_directory(path, ec)) {
    return Error{fmt::format("{}: error: is a directory, not a file", path)};
  }
  if (fs::exists(path, ec) && !fs::is_regular_file(path, ec)) {
    // A device or pipe (/dev/null, /dev/full, a FIFO): write into it; renaming a temporary
    // file over it would replace the device node.
    const int fd = ::open(path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
    if (fd < 0) return Error{fmt::format("{}: error: cannot open output: {}", path, errno_text())};
    const bool ok = write_all(fd, content);
    const std::string reason = ok ? "" : errno_text();
    const bool closed = ::close(fd) == 0;
    if (!ok || !closed) {
      return Error{fmt::format("{}: error: cannot write output: {}", path, ok ? errno_text() : reason)};
    }
    return true;
  }
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string name = ".";
  name += target.filename().string();
  name += ".ndcomp-XXXXXX";
  std::string tmp = (dir / name).string();
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) return Error{fmt::format("{}: error: cannot create output: {}", path, errno_text())};
  bool ok = write_all(fd, content) && ::fsync(fd) == 0;
  std::string reason = ok ? "" : errno_text();
  if (::close(fd) != 0 && ok) {
    ok = false;
    reason = errno_text();
  }
  // mkstemp creates 0600; give the output the usual permissions (0666 less umask).
  const mode_t mask = ::umask(0);
  ::umask(mask);
  if (ok && ::chmod(tmp.c_str(), 0666 & ~mask) != 0) {
    ok = false;
    reason = errno_text();
  }
  if (ok && std::rename(tmp.c_str(), path.c_str()) != 0) {
    ok = false;
    reason = errno_text();
  }
  if (!ok) {
    ::unlink(tmp.c_str());
    return Error{fmt::format("{}: error: cannot write output: {}", path, reason)};
  }
  return true;
}

}  // namespace ndcomp
