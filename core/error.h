// Typed errors shared by every dsag library.
//
// Bad input raises InputError naming the source (a file or a stream name), the
// field and what was expected versus found. Commands map InputError to exit
// code 1 and anything else to exit code 2 (see cli/).
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>

namespace dsag::core {

class InputError : public std::runtime_error {
 public:
  InputError(std::string source, std::string field, std::string message)
      : std::runtime_error(Format(source, field, message)),
        source_(std::move(source)),
        field_(std::move(field)) {}

  const std::string& source() const { return source_; }
  const std::string& field() const { return field_; }

 private:
  static std::string Format(const std::string& source, const std::string& field,
                            const std::string& message) {
    std::string out = source;
    if (!field.empty()) out += ": " + field;
    return out + ": " + message;
  }

  std::string source_;
  std::string field_;
};

// A usage or configuration mistake (bad flag value, invalid option struct).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Another process of the same job failed or never came (the data-parallel
// rendezvous, a collective that timed out): commands exit 2 with the message.
class PeerError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The environment failed, not the input: a full disk, a quota, an I/O error,
// a read-only filesystem. Commands exit 2 with the message; prep never turns
// one into a reject (the video is redone by --resume once space is freed).
class EnvironmentError : public std::runtime_error {
 public:
  EnvironmentError(std::string path, int error_number, const std::string& doing)
      : std::runtime_error(path + ": " + Describe(error_number) + " (" + doing + ")"),
        path_(std::move(path)),
        error_number_(error_number) {}

  const std::string& path() const { return path_; }
  int error_number() const { return error_number_; }

  // ENOSPC, EDQUOT, EIO, EROFS, EFBIG: failures of the machine, not the data.
  static bool IsEnvironmentErrno(int e) {
    return e == ENOSPC || e == EDQUOT || e == EIO || e == EROFS || e == EFBIG;
  }
  static std::string Describe(int e) {
    switch (e) {
      case ENOSPC: return "no space left on device";
      case EDQUOT: return "disk quota exceeded";
      case EIO: return "input/output error";
      case EROFS: return "read-only file system";
      case EFBIG: return "file too large for this file system";
      default: return "system error " + std::to_string(e);
    }
  }

 private:
  std::string path_;
  int error_number_;
};

// The error of a system call on `path` that failed with `err` while
// `doing`: EnvironmentError for the machine's failures, else InputError
// ("<doing>: <strerror>").
[[noreturn]] inline void ThrowSystemError(const std::string& path, int err, const std::string& doing) {
  if (EnvironmentError::IsEnvironmentErrno(err)) throw EnvironmentError(path, err, doing);
  throw InputError(path, "", doing + ": " + std::strerror(err));
}

// Renders text or bytes read from a file for an error message: quoted,
// printable ASCII kept, everything else (and the quote and backslash)
// escaped as \xNN, cut after max_len characters with "...".
inline std::string QuoteForError(std::string_view s, size_t max_len = 80) {
  std::string out = "'";
  for (size_t i = 0; i < s.size() && i < max_len; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f && c != '\'' && c != '\\') {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    }
  }
  if (s.size() > max_len) out += "...";
  return out + "'";
}

}  // namespace dsag::core
