#pragma once

// Helpers shared by the tests: temporary folders and the shared recordings.

#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace hull_modelling {
namespace test {

/// A fresh folder under /tmp, removed with its content on destruction.
class TempDir {
 public:
  TempDir() {
    char pattern[] = "/tmp/hull_modelling_test_XXXXXX";
    const char* dir = ::mkdtemp(pattern);
    if (dir == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = dir;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  /// Names of the entries in the folder.
  std::vector<std::string> list() const {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(path_)) {
      names.push_back(e.path().filename().string());
    }
    return names;
  }

 private:
  std::string path_;
};

inline void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// The number after the first `"key": ` at or after `from` in a JSON text; NaN
/// without one.
inline double jsonNumber(const std::string& json, const std::string& key, size_t from = 0) {
  const size_t at = json.find("\"" + key + "\": ", from);
  return at == std::string::npos ? std::nan("")
                                 : std::strtod(json.c_str() + at + key.size() + 4, nullptr);
}

/// Path of a file in the shared recordings (HULL_MODELLING_DATA overrides the
/// folder found at configure time).
inline std::string dataPath(const std::string& relative) {
  const char* env = std::getenv("HULL_MODELLING_DATA");
  const std::string root = env ? env : HULL_MODELLING_DATA_DIR;
  return root + "/" + relative;
}

inline bool fileExists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

struct CommandResult {
  int status = -1;     ///< exit status, -1 when the command did not exit normally
  std::string output;  ///< stdout and stderr together
};

/// Runs a shell command and collects its output.
inline CommandResult runCommand(const std::string& command) {
  CommandResult r;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return r;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.output.append(buffer, n);
  const int status = ::pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// The setup of a fixture's test suite. An exception thrown out of
/// SetUpTestSuite only skips the suite's tests (and rostest counts the run as a
/// success): run() keeps it, and the fixture's SetUp fails each test with it.
class SuiteSetup {
 public:
  template <typename F>
  void run(F&& setup) {
    try {
      setup();
    } catch (const std::exception& e) {
      error_ = std::string("setup failed: ") + e.what();
    }
  }
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }

 private:
  std::string error_;
};

}  // namespace test
}  // namespace hull_modelling

/// Skips the test, saying why, when a shared recording is not there.
#define HULL_REQUIRE_DATA(path)                                               \
  do {                                                                        \
    if (!::hull_modelling::test::fileExists(path)) {                          \
      GTEST_SKIP() << "shared recording not found: " << (path)                \
                   << " (set HULL_MODELLING_DATA to the shared/data folder)"; \
    }                                                                         \
  } while (0)
