#include <stdexcept>

#include <gtest/gtest.h>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"
#include "test_support.h"

using namespace hull_modelling::common;
using hull_modelling::test::readText;
using hull_modelling::test::TempDir;

TEST(AtomicFile, WritesAndReplaces) {
  TempDir dir;
  writeFileAtomically(dir.file("f.txt"), [](std::ostream& o) { o << "first"; });
  EXPECT_EQ(readText(dir.file("f.txt")), "first");
  writeFileAtomically(dir.file("f.txt"), [](std::ostream& o) { o << "second"; });
  EXPECT_EQ(readText(dir.file("f.txt")), "second");
  EXPECT_EQ(dir.list().size(), 1u);
}

TEST(AtomicFile, AFailingWriterLeavesTheOldFileAndNoTemporary) {
  TempDir dir;
  writeFileAtomically(dir.file("f.txt"), [](std::ostream& o) { o << "kept"; });
  EXPECT_THROW(writeFileAtomically(dir.file("f.txt"),
                                   [](std::ostream& o) {
                                     o << "partial";
                                     throw std::runtime_error("disk on fire");
                                   }),
               std::runtime_error);
  EXPECT_EQ(readText(dir.file("f.txt")), "kept");
  EXPECT_EQ(dir.list().size(), 1u);
}

TEST(AtomicFile, UnwritableFolderIsAnIoErrorNamingThePath) {
  try {
    writeFileAtomically("/nonexistent_folder_hull/f.ply", [](std::ostream& o) { o << "x"; });
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_folder_hull/f.ply"), std::string::npos);
  }
}
