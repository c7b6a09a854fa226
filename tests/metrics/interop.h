// Helpers shared by the metrics tests: a scratch folder, raw little-endian
// dumps for tests/metrics/reference.py, and running that script through
// Debian's python3 (which has numpy and scipy).
#pragma once

#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "metrics/mmd.h"

namespace dsag::metrics::testing {

// The repository root: $DSAG_SOURCE_DIR under ctest, else derived from this
// header's own path (tests/metrics/interop.h).
inline std::filesystem::path SourceDir() {
  if (const char* dir = std::getenv("DSAG_SOURCE_DIR")) return dir;
  return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path();
}

inline std::string Python() {
  if (const char* python = std::getenv("DSAG_PYTHON")) return python;
  return "/usr/bin/python3";
}

// A fresh folder under the system temp dir, removed with the object.
class ScratchDir {
 public:
  ScratchDir() {
    static int counter = 0;
    path_ = std::filesystem::temp_directory_path() /
            ("dsag_metrics_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code error;
    std::filesystem::remove_all(path_, error);
  }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

template <typename T>
void WriteRaw(const std::string& path, const T* data, size_t count) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(count * sizeof(T)));
  if (!out) throw std::runtime_error("cannot write " + path);
}

inline void WriteRaw(const std::string& path, const RowMatrix& m) {
  WriteRaw(path, m.data(), static_cast<size_t>(m.size()));
}

inline void WriteRaw(const std::string& path, const std::vector<int64_t>& v) {
  WriteRaw(path, v.data(), v.size());
}

// Runs `code` (a Python program) with Debian's interpreter; returns stdout.
inline std::string RunPythonCode(const std::string& code, const ScratchDir& dir) {
  const std::string script = dir.File("snippet.py");
  {
    std::ofstream out(script);
    out << code;
  }
  const std::string command = Python() + " " + script;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) throw std::runtime_error("cannot run " + command);
  std::string output;
  std::array<char, 4096> buffer;
  size_t got;
  while ((got = fread(buffer.data(), 1, buffer.size(), pipe.get())) > 0)
    output.append(buffer.data(), got);
  return output;
}

// Runs tests/metrics/reference.py with `args`; parses its JSON line.
inline nlohmann::json RunReference(const std::string& args) {
  const std::string script = (SourceDir() / "tests" / "metrics" / "reference.py").string();
  const std::string command = Python() + " " + script + " " + args;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) throw std::runtime_error("cannot run " + command);
  std::string output;
  std::array<char, 4096> buffer;
  size_t got;
  while ((got = fread(buffer.data(), 1, buffer.size(), pipe.get())) > 0)
    output.append(buffer.data(), got);
  if (output.empty()) throw std::runtime_error("no output from: " + command);
  return nlohmann::json::parse(output);
}

// Gaussian rows, deterministic for a seed.
inline RowMatrix RandomRows(int64_t rows, int64_t cols, uint32_t seed, double scale = 1.0,
                            double shift = 0.0) {
  std::mt19937 engine(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  RowMatrix m(rows, cols);
  for (int64_t i = 0; i < m.size(); ++i) m.data()[i] = shift + scale * normal(engine);
  return m;
}

}  // namespace dsag::metrics::testing
