#include "cli/output_guard.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <mutex>

#include "core/error.h"

namespace dsag::cli {

namespace fs = std::filesystem;

namespace {

// Absolute, normalised, with every link of the existing part resolved; a
// path whose links cannot be resolved (a loop) stays lexical.
fs::path Resolve(const std::string& p) {
  std::error_code ec;
  fs::path abs = fs::absolute(p, ec);
  if (ec) return fs::path(p).lexically_normal();
  fs::path resolved = fs::weakly_canonical(abs, ec);
  if (ec) return abs.lexically_normal();
  // weakly_canonical keeps a trailing separator of a folder ("a/b/").
  if (!resolved.has_filename() && resolved.has_parent_path() && resolved != resolved.root_path())
    resolved = resolved.parent_path();
  return resolved;
}

// Whether `inner` is `outer` or lies below it.
bool Within(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i) {
    if (o->empty()) continue;  // A trailing separator.
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

// Lock files to remove when a signal ends the process (async-signal-safe:
// fixed slots, unlink only).
constexpr int kMaxSignalSlots = 16;
std::array<std::atomic<char*>, kMaxSignalSlots> g_signal_slots{};
std::once_flag g_handlers_once;

void OnSignal(int signal_number) {
  for (auto& slot : g_signal_slots) {
    char* path = slot.load();
    if (path != nullptr) ::unlink(path);
  }
  std::signal(signal_number, SIG_DFL);
  std::raise(signal_number);
}

void InstallHandlers() {
  std::call_once(g_handlers_once, [] {
    for (int s : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction current {};
      // Leave a handler someone else installed alone.
      if (sigaction(s, nullptr, &current) == 0 && current.sa_handler != SIG_DFL) continue;
      struct sigaction action {};
      action.sa_handler = OnSignal;
      sigemptyset(&action.sa_mask);
      sigaction(s, &action, nullptr);
    }
  });
}

std::string ReadHolder(int fd) {
  char buf[64] = {};
  const ssize_t n = ::pread(fd, buf, sizeof(buf) - 1, 0);
  std::string text = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  for (char c : text)
    if (c < '0' || c > '9') return "";
  return text;
}

bool ProcessAlive(const std::string& pid_text) {
  if (pid_text.empty()) return false;
  const long pid = std::strtol(pid_text.c_str(), nullptr, 10);
  if (pid <= 0) return false;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

bool FlockUnsupported(int e) { return e == ENOLCK || e == EOPNOTSUPP || e == EINVAL || e == ENOSYS; }

}  // namespace

std::string LockPathOf(const std::string& output) {
  std::string p = output;
  while (p.size() > 1 && p.back() == '/') p.pop_back();
  return p + ".lock";
}

struct OutputGuard::Lock {
  std::string path;
  int fd = -1;
  int slot = -1;

  ~Lock() {
    if (slot >= 0) {
      char* p = g_signal_slots[static_cast<size_t>(slot)].exchange(nullptr);
      std::free(p);
    }
    // Only a lock taken is removed. Unlink first, then release: a waiter that
    // opened the old file sees a different inode than the path's and starts
    // again.
    if (fd < 0) return;
    ::unlink(path.c_str());
    ::close(fd);
  }
};

namespace {

[[noreturn]] void Held(const std::string& output, const std::string& option, const std::string& lock,
                       const std::string& pid) {
  throw core::UsageError(option + " " + output + " is being written by another dsag run (pid " +
                         (pid.empty() ? std::string("unknown") : pid) + ", lock " + lock +
                         "); wait for it to finish or choose another " + option);
}

[[noreturn]] void CannotLock(const std::string& lock, int err) {
  if (core::EnvironmentError::IsEnvironmentErrno(err))
    throw core::EnvironmentError(lock, err, "creating the output's lock file");
  throw core::UsageError("cannot create the lock file " + lock + ": " + std::strerror(err));
}

void WritePid(int fd) {
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) < 0) {
    // The pid is only for the message of a second writer; the lock holds.
  }
}

// Whether `fd` is still the file at `path` (not one unlinked by its last holder).
bool SameFile(int fd, const std::string& path) {
  struct stat a {}, b {};
  return ::fstat(fd, &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
         a.st_ino == b.st_ino;
}

}  // namespace

std::string CheckOutputPaths(const std::vector<GuardedOutput>& outputs,
                             const std::vector<GuardedInput>& inputs) {
  std::vector<fs::path> seen;
  for (const GuardedOutput& o : outputs) {
    if (o.path.empty()) return o.option + " is empty: give a path to write";
    const fs::path out = Resolve(o.path);
    for (size_t k = 0; k < seen.size(); ++k)
      if (seen[k] == out)
        return o.option + " " + o.path + " is also " + outputs[k].option + ": give two paths";
    seen.push_back(out);
    for (const GuardedInput& i : inputs) {
      if (i.path.empty()) continue;
      const fs::path in = Resolve(i.path);
      std::error_code ec;
      const bool in_is_folder = fs::is_directory(in, ec);
      if (out == in) {
        if (i.may_be_rewritten && !o.folder && !in_is_folder) continue;
        return o.option + " " + o.path + " is the input " + i.option + " " + i.path +
               " itself: writing it would destroy the input; choose another " + o.option;
      }
      if (in_is_folder && Within(out, in))
        return o.option + " " + o.path + " lies inside the input folder " + i.option + " " +
               i.path + ": write it outside the input tree";
    }
  }
  return "";
}

OutputGuard::OutputGuard(std::vector<GuardedOutput> outputs, std::vector<GuardedInput> inputs) {
  if (const std::string problem = CheckOutputPaths(outputs, inputs); !problem.empty())
    throw core::UsageError(problem);
  InstallHandlers();
  for (const GuardedOutput& o : outputs) {
    const std::string lock = LockPathOf(o.path);
    const fs::path parent = fs::absolute(lock).parent_path();
    std::error_code ec;
    if (!fs::is_directory(parent, ec)) {
      if (!o.folder)
        throw core::UsageError(o.option + " " + o.path + ": the folder " + parent.string() +
                               " does not exist");
      fs::create_directories(parent, ec);
      if (ec)
        throw core::UsageError(o.option + " " + o.path + ": cannot make the folder " +
                               parent.string() + " (" + ec.message() + ")");
    }
    auto held = std::make_unique<Lock>();
    held->path = lock;
    for (int attempt = 0;; ++attempt) {
      if (attempt == 100) Held(o.path, o.option, lock, "");
      // A new lock file: ours, unless a racer locks it first.
      int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
      const bool created = fd >= 0;
      if (!created) {
        if (errno != EEXIST) CannotLock(lock, errno);
        fd = ::open(lock.c_str(), O_RDWR | O_CLOEXEC);
        if (fd < 0) {
          if (errno == ENOENT) continue;  // Its holder just removed it.
          CannotLock(lock, errno);
        }
      }
      if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
        // Ours: a new file, or one left by a holder that died (the kernel
        // released its lock). It must still be the file at the path.
        if (!SameFile(fd, lock)) {
          ::close(fd);
          continue;
        }
        held->fd = fd;
        break;
      }
      const int err = errno;
      if (err == EWOULDBLOCK) {
        const std::string pid = ReadHolder(fd);
        ::close(fd);
        Held(o.path, o.option, lock, pid);
      }
      if (!FlockUnsupported(err)) {
        ::close(fd);
        CannotLock(lock, err);
      }
      // No flock on this file system (some network file systems): the file
      // with its pid is the lock; one whose process is gone is stale.
      if (created) {
        held->fd = fd;
        break;
      }
      const std::string pid = ReadHolder(fd);
      ::close(fd);
      if (ProcessAlive(pid)) Held(o.path, o.option, lock, pid);
      ::unlink(lock.c_str());
    }
    WritePid(held->fd);
    for (int s = 0; s < kMaxSignalSlots; ++s) {
      char* expected = nullptr;
      char* copy = strdup(lock.c_str());
      if (g_signal_slots[static_cast<size_t>(s)].compare_exchange_strong(expected, copy)) {
        held->slot = s;
        break;
      }
      std::free(copy);
    }
    locks_.push_back(std::move(held));
  }
}

OutputGuard::~OutputGuard() {
  // Release in reverse order of taking.
  while (!locks_.empty()) locks_.pop_back();
}

}  // namespace dsag::cli
