#include "common/files.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>

#include "common/error.h"

namespace mtp {
namespace fs = std::filesystem;

namespace {

constexpr const char* kTempInfix = ".tmp-";

bool ProcessRuns(long pid) { return pid > 0 && (::kill(pid, 0) == 0 || errno == EPERM); }

// The nearest ancestor of `path` (itself included) that exists.
fs::path NearestExisting(fs::path p) {
  std::error_code ec;
  p = fs::absolute(p, ec).lexically_normal();
  while (!p.empty() && !fs::exists(p, ec) && p != p.root_path()) p = p.parent_path();
  return p;
}

void CheckUnder(const fs::path& target, const std::string& what) {
  std::error_code ec;
  const fs::path base = NearestExisting(target.parent_path().empty() ? "." : target.parent_path());
  if (!fs::is_directory(base, ec))
    throw InputError(Msg(what, ": '", base.string(), "' is a file, not a folder"));
  if (::access(base.c_str(), W_OK | X_OK) != 0)
    throw InputError(Msg(what, ": folder '", base.string(), "' is not writable"));
}

}  // namespace

std::string TempPathFor(const std::string& path) {
  const fs::path p(path);
  return (p.parent_path() / ("." + p.filename().string() + kTempInfix + std::to_string(::getpid())))
      .string();
}

int RemoveStaleTemps(const std::string& path) {
  const fs::path p(path);
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  const std::string prefix = "." + p.filename().string() + kTempInfix;
  int removed = 0;
  std::error_code ec;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    if (ProcessRuns(std::stol(digits))) continue;
    std::error_code rm;
    if (fs::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

void CheckOutputFile(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (path.empty()) throw InputError(Msg(what, ": the path is empty"));
  if (fs::is_directory(path, ec)) throw InputError(Msg(what, " is a folder, not a file"));
  CheckUnder(fs::path(path), what);
}

void CheckOutputFolder(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (path.empty()) throw InputError(Msg(what, ": the path is empty"));
  if (fs::exists(path, ec) && !fs::is_directory(path, ec))
    throw InputError(Msg(what, " is a file, not a folder"));
  CheckUnder(fs::path(path) / "x", what);
}

FolderLock::FolderLock(const std::string& dir, const std::string& what) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  const std::string path = (fs::path(dir) / ".lock").string();
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw SystemError(Msg("cannot open lock file '", path, "': ", std::strerror(errno)));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char buf[32] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof(buf) - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (err != EWOULDBLOCK)
      throw SystemError(Msg("cannot lock '", path, "': ", std::strerror(err)));
    std::string holder = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
    holder = holder.substr(0, holder.find_first_not_of("0123456789"));
    throw InputError(Msg(what, " '", dir, "' is in use by ",
                         holder.empty() ? std::string("another process") : Msg("process ", holder),
                         " (", path, "); wait for it to finish"));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
    // The lock holds without the PID; only the message of a second process is poorer.
  }
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

}  // namespace mtp
