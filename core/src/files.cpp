#include "ndcomp/core/files.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <limits.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>

#include "ndcomp/core/memory.hpp"

namespace ndcomp {

namespace {

// The temporary files not yet committed, in fixed storage so that a signal handler may read
// them (async-signal-safe: no allocation, no locks; only the main thread writes outputs).
constexpr std::size_t kMaxTemporaries = 8;
std::array<std::array<char, PATH_MAX>, kMaxTemporaries> g_temporaries{};
std::array<volatile std::sig_atomic_t, kMaxTemporaries> g_live{};

int register_temporary(const std::string& path) {
  if (path.size() >= PATH_MAX) return -1;
  for (std::size_t i = 0; i < kMaxTemporaries; ++i) {
    if (g_live[i]) continue;
    std::memcpy(g_temporaries[i].data(), path.c_str(), path.size() + 1);
    g_live[i] = 1;
    return static_cast<int>(i);
  }
  return -1;
}

void release_temporary(int slot) {
  if (slot >= 0) g_live[static_cast<std::size_t>(slot)] = 0;
}

extern "C" void remove_temporaries_and_exit(int signal_number) {
  for (std::size_t i = 0; i < kMaxTemporaries; ++i) {
    if (g_live[i]) ::unlink(g_temporaries[i].data());
  }
  static constexpr char kMessage[] = "\nndcomp: interrupted; unfinished output files removed, the input untouched\n";
  [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
  ::_exit(128 + signal_number);
}

}  // namespace

void remove_outputs_on_interrupt() {
  struct sigaction action {};
  action.sa_handler = remove_temporaries_and_exit;
  sigemptyset(&action.sa_mask);
  for (const int s : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(s, &action, nullptr);
}

namespace {

std::string errno_text() { return std::strerror(errno); }

/// Whether `path` is the file standard input reads (`ndcomp check - --emit p.nc < p.nc`).
bool is_standard_input(const std::string& path) {
  struct stat in {
  }, out{};
  return ::fstat(STDIN_FILENO, &in) == 0 && ::stat(path.c_str(), &out) == 0 && S_ISREG(in.st_mode) &&
         in.st_dev == out.st_dev && in.st_ino == out.st_ino;
}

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

/// Removes the temporaries `prefix`PID-XXXXXX in `dir` whose process no longer runs: what a run
/// killed by SIGKILL (no handler can run) left of the same output.
void remove_stale_temporaries(const std::filesystem::path& dir, const std::string& prefix) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (!name.starts_with(prefix)) continue;
    long pid = 0;
    const auto [end, error] = std::from_chars(name.data() + prefix.size(), name.data() + name.size(), pid);
    if (error != std::errc() || end == name.data() + name.size() || *end != '-' || pid <= 0) continue;
    if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) std::filesystem::remove(e.path(), ec);
  }
}

/// Reads a stream to its end, or to one byte past `max_bytes` (then refused by the caller).
std::string read_stream(std::istream& in, std::size_t max_bytes) {
  std::array<char, 1 << 16> chunk;
  std::string content;
  content.reserve(max_bytes + chunk.size());  // address space only: no doubling to twice the bound
  while (content.size() <= max_bytes && in.read(chunk.data(), chunk.size()).gcount() > 0) {
    content.append(chunk.data(), static_cast<std::size_t>(in.gcount()));
  }
  content.shrink_to_fit();
  return content;
}

Error too_large(const std::string& path, std::size_t max_bytes) {
  const std::string bound =
      max_bytes >= (1u << 20) ? fmt::format("{} MiB", max_bytes >> 20) : fmt::format("{} bytes", max_bytes);
  return Error::at(path, {}, fmt::format("larger than the {} an input may have", bound));
}

}  // namespace

Expected<std::string> read_file(const std::string& path, std::size_t max_bytes) {
  if (path == "-") {
    std::string content = read_stream(std::cin, max_bytes);
    if (content.size() > max_bytes) return too_large("<stdin>", max_bytes);
    return content;
  }
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return Error::at(path, {}, "is a directory, not a file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error::at(path, {}, fmt::format("cannot open: {}", errno_text()));
  std::string content;
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size > 0) {
    if (static_cast<std::size_t>(size) > max_bytes) return too_large(path, max_bytes);
    reserve_huge(content, static_cast<std::size_t>(size));
    content.resize(static_cast<std::size_t>(size));
    in.seekg(0, std::ios::beg);
    in.read(content.data(), size);
  } else {  // a pipe or a special file: read until the end (/dev/zero has none)
    in.clear();
    in.seekg(0, std::ios::beg);
    content = read_stream(in, max_bytes);
    if (content.size() > max_bytes) return too_large(path, max_bytes);
  }
  if (in.bad()) return Error::at(path, {}, fmt::format("read failed: {}", errno_text()));
  return content;
}

Expected<OutputFile> OutputFile::open(const std::string& path, const WriteOptions& options) {
  namespace fs = std::filesystem;
  OutputFile f;
  f.path_ = path;
  if (path == "-") {
    f.mode_ = Mode::kStdout;
    return f;
  }
  std::error_code ec;
  for (const std::string& input : options.protected_inputs) {
    if (options.allow_overwrite_input || input.empty() || !fs::exists(path, ec)) continue;
    if (input == "-" ? is_standard_input(path) : fs::equivalent(path, input, ec)) {
      return Error::at(path, {},
                       fmt::format("output would overwrite the input {}; choose another output",
                                   input == "-" ? "(standard input)" : input));
    }
  }
  if (fs::is_directory(path, ec)) {
    return Error::at(path, {}, "is a directory, not a file");
  }
  const bool link = fs::is_symlink(path, ec);
  if ((fs::exists(path, ec) && !fs::is_regular_file(path, ec)) || (link && !fs::exists(path, ec))) {
    // A device or pipe (/dev/null, /dev/full, a FIFO, /dev/stdout on a pipe), or a link to
    // nothing yet: write into it; renaming a temporary file over it would replace the node.
    f.fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (f.fd_ < 0) return Error::at(path, {}, fmt::format("cannot open output: {}", errno_text()));
    f.mode_ = Mode::kDevice;
    return f;
  }
  // Through a link (/dev/stdout to a file, a link of the user's) the file it names is replaced,
  // never the link itself.
  const fs::path target = link ? fs::canonical(path, ec) : fs::path(path);
  if (ec) return Error::at(path, {}, fmt::format("cannot resolve output link: {}", ec.message()));
  f.target_ = target.string();
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  // ".NAME.ndcomp-PID-XXXXXX", NAME shortened where the whole would pass the 255 bytes a name
  // may have; the process id tells a temporary that a killed run left (SIGKILL) from a live one.
  constexpr std::size_t kNameMax = 255;
  const std::string pid = std::to_string(::getpid());
  const std::string stem = target.filename().string();
  const std::string prefix = fmt::format(".{}.ndcomp-", std::string_view(stem).substr(0, kNameMax - 16 - pid.size()));
  remove_stale_temporaries(dir, prefix);
  f.temporary_ = (dir / fmt::format("{}{}-XXXXXX", prefix, pid)).string();
  f.fd_ = ::mkstemp(f.temporary_.data());
  if (f.fd_ < 0) {
    f.temporary_.clear();
    return Error::at(path, {}, fmt::format("cannot create output: {}", errno_text()));
  }
  f.mode_ = Mode::kTemporary;
  f.slot_ = register_temporary(f.temporary_);
  return f;
}

OutputFile::OutputFile(OutputFile&& o) noexcept
    : path_(std::move(o.path_)),
      target_(std::move(o.target_)),
      temporary_(std::move(o.temporary_)),
      fd_(o.fd_),
      mode_(o.mode_),
      slot_(o.slot_) {
  o.fd_ = -1;
  o.temporary_.clear();
  o.slot_ = -1;
}

OutputFile::~OutputFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!temporary_.empty()) ::unlink(temporary_.c_str());  // not committed: leave nothing
  release_temporary(slot_);
}

Expected<void> OutputFile::write(std::string_view piece) {
  if (mode_ == Mode::kStdout) {
    std::cout.write(piece.data(), static_cast<std::streamsize>(piece.size()));
    if (!std::cout) return Error::at("<stdout>", {}, "write failed");
    return {};
  }
  if (!write_all(fd_, piece)) {
    return Error::at(path_, {}, fmt::format("cannot write output: {}", errno_text()));
  }
  return {};
}

Expected<void> OutputFile::commit() {
  if (mode_ == Mode::kStdout) {
    std::cout.flush();
    if (!std::cout) return Error::at("<stdout>", {}, "write failed");
    return {};
  }
  bool ok = mode_ == Mode::kDevice || ::fsync(fd_) == 0;
  std::string reason = ok ? "" : errno_text();
  if (::close(fd_) != 0 && ok) {
    ok = false;
    reason = errno_text();
  }
  fd_ = -1;
  if (mode_ == Mode::kTemporary) {
    // mkstemp creates 0600; give the output the usual permissions (0666 less umask).
    const mode_t mask = ::umask(0);
    ::umask(mask);
    if (ok && ::chmod(temporary_.c_str(), 0666 & ~mask) != 0) {
      ok = false;
      reason = errno_text();
    }
    if (ok && std::rename(temporary_.c_str(), target_.c_str()) != 0) {
      ok = false;
      reason = errno_text();
    }
    if (ok) {
      temporary_.clear();  // it is the output now
      release_temporary(slot_);
      slot_ = -1;
    }
  }
  if (!ok) return Error::at(path_, {}, fmt::format("cannot write output: {}", reason));
  return {};
}

Expected<void> write_file_atomically(const std::string& path, std::string_view content, const WriteOptions& options) {
  auto f = OutputFile::open(path, options);
  if (!f) return f.failure();
  if (auto w = f->write(content); !w) return w;
  return f->commit();
}

}  // namespace ndcomp
