// A short, deterministic run of the fuzz target's checks (fuzz/fuzz_leica.cpp)
// over its seeds and mutations of them, and of the libFuzzer build when present.

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "test_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

std::vector<std::string> seeds() {
  std::vector<std::string> out;
  for (const auto& entry : std::filesystem::directory_iterator(LEICA_FUZZ_CORPUS)) {
    out.push_back(hull_modelling::test::readText(entry.path().string()));
  }
  return out;
}

void run(const std::string& input) {
  LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size());
}

}  // namespace

TEST(LeicaFuzz, SeedsAndMutationsPassTheChecks) {
  const std::vector<std::string> inputs = seeds();
  ASSERT_GE(inputs.size(), 5u);
  std::mt19937 rng(7);
  for (const std::string& seed : inputs) {
    run(seed);
    for (int k = 0; k < 300; ++k) {
      std::string m = seed;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits && !m.empty(); ++e) {
        const size_t at = 1 + rng() % std::max<size_t>(1, m.size() - 1);
        switch (rng() % 4) {
          case 0:  // flip a byte
            if (at < m.size()) m[at] = static_cast<char>(rng());
            break;
          case 1:  // cut the end
            m.resize(at);
            break;
          case 2:  // drop a byte
            if (at < m.size()) m.erase(at, 1);
            break;
          default:  // insert a byte
            m.insert(m.begin() + static_cast<std::ptrdiff_t>(std::min(at, m.size())),
                     static_cast<char>(rng()));
        }
      }
      run(m);
    }
  }
}

TEST(LeicaFuzz, LibFuzzerBuildRunsBriefly) {
  if (!hull_modelling::test::fileExists(LEICA_FUZZ_EXE)) {
    GTEST_SKIP() << "fuzz_leica is not built (cmake --build <build> --target fuzzers)";
  }
  hull_modelling::test::TempDir corpus;
  for (const auto& entry : std::filesystem::directory_iterator(LEICA_FUZZ_CORPUS)) {
    std::filesystem::copy(entry.path(), corpus.path());
  }
  const std::string log = corpus.file("fuzz.log");
  const std::string command = std::string("'") + LEICA_FUZZ_EXE + "' -max_total_time=5 '" +
                              corpus.path() + "' >'" + log + "' 2>&1";
  const int raw = std::system(command.c_str());
  EXPECT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << hull_modelling::test::readText(log);
}
