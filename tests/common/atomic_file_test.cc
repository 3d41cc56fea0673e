#include "services/common/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/common/test_support.h"

namespace msact {
namespace {

namespace fs = std::filesystem;

std::string Read(const fs::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(AtomicFileTest, WritesAndReplacesAFileWholeAndLeavesNoPartial) {
  testing::ScopedTempDir dir("msact_atomic_file");
  const fs::path path = dir.path() / "stage.json";
  WriteFileAtomically(path, "{\"step\": 1}\n");
  EXPECT_EQ(Read(path), "{\"step\": 1}\n");
  WriteFileAtomically(path, "{}");
  EXPECT_EQ(Read(path), "{}");
  EXPECT_FALSE(fs::exists(path.string() + ".partial"));
}

// /dev/full takes opens and fails every write with ENOSPC, as a full disk does.
TEST(AtomicFileTest, AFullDiskLeavesTheOldFileAndSaysWhichAndWhy) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  testing::ScopedTempDir dir("msact_atomic_file_full");
  const fs::path path = dir.path() / "stage.json";
  WriteFileAtomically(path, "the record so far");
  fs::create_symlink("/dev/full", path.string() + ".partial");
  try {
    WriteFileAtomically(path, std::string(64 * 1024, 'x'));
    FAIL() << "wrote to a full disk";
  } catch (const FileWriteError& error) {
    EXPECT_NE(std::string(error.what()).find(path.string()), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("No space left on device"), std::string::npos)
        << error.what();
  }
  EXPECT_EQ(Read(path), "the record so far");
  EXPECT_FALSE(fs::exists(fs::symlink_status(path.string() + ".partial")));
  EXPECT_THROW(WriteFileAtomically(dir.path() / "absent" / "x.json", "{}"), FileWriteError);
}

}  // namespace
}  // namespace msact
