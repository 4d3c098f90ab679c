// common/files.h: temporaries of killed writes, output paths checked up front, folder locks
// between processes (a child process plays the second run).
#include "common/files.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/error.h"
#include "tests/temp_dir.h"

namespace mtp {
namespace {
namespace fs = std::filesystem;

class FilesTest : public ::testing::Test {
 protected:
  std::string Path(const std::string& name) const { return tmp_.Path(name); }
  void Touch(const std::string& name) const { std::ofstream(Path(name)) << "x"; }
  test::TempDir tmp_{"files_test"};
};

// Runs `body` in a child process; returns its exit status (0 = body returned normally).
template <typename F>
int InChild(F body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    int code = 0;
    try {
      body();
    } catch (const InputError& e) {
      code = std::string(e.what()).find("is in use by process " + std::to_string(::getppid())) !=
                     std::string::npos
                 ? 42
                 : 43;
    } catch (...) {
      code = 44;
    }
    ::_exit(code);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_F(FilesTest, StaleTemporariesAreRemovedAndLiveOnesKept) {
  const std::string target = Path("r.json");
  EXPECT_EQ(fs::path(TempPathFor(target)).filename().string(),
            ".r.json.tmp-" + std::to_string(::getpid()));
  Touch(fs::path(TempPathFor(target)).filename().string());  // this (running) process's
  Touch(".r.json.tmp-4194300");                              // a PID above any live one here
  Touch(".r.json.tmp-12x");                                  // not ours: no PID
  Touch(".other.json.tmp-4194300");                          // another target's
  EXPECT_EQ(RemoveStaleTemps(target), 1);
  EXPECT_TRUE(fs::exists(TempPathFor(target)));
  EXPECT_FALSE(fs::exists(Path(".r.json.tmp-4194300")));
  EXPECT_TRUE(fs::exists(Path(".r.json.tmp-12x")));
  EXPECT_TRUE(fs::exists(Path(".other.json.tmp-4194300")));
}

TEST_F(FilesTest, OutputPathsAreCheckedBeforeWork) {
  Touch("file");
  fs::create_directories(Path("folder"));
  EXPECT_NO_THROW(CheckOutputFile(Path("new.json"), "out"));
  EXPECT_NO_THROW(CheckOutputFile(Path("a/b/new.json"), "out"));  // folders made by the writer
  EXPECT_NO_THROW(CheckOutputFolder(Path("folder"), "out"));
  EXPECT_NO_THROW(CheckOutputFolder(Path("x/y"), "out"));
  EXPECT_THROW(CheckOutputFile(Path("folder"), "out"), InputError);
  EXPECT_THROW(CheckOutputFile(Path("file/new.json"), "out"), InputError);
  EXPECT_THROW(CheckOutputFolder(Path("file"), "out"), InputError);
  EXPECT_THROW(CheckOutputFolder(Path("file/sub"), "out"), InputError);
  EXPECT_THROW(CheckOutputFile("", "out"), InputError);
  try {
    CheckOutputFile(Path("file/new.json"), "--out 'z'");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "--out 'z': '" + Path("file") + "' is a file, not a folder");
  }
}

TEST_F(FilesTest, ASecondProcessIsRefusedWhileTheLockIsHeldAndTakesItAfter) {
  const std::string locked = Path("results");
  {
    FolderLock lock(locked, "results folder");
    EXPECT_EQ(InChild([&] { FolderLock second(locked, "results folder"); }), 42);
  }
  EXPECT_EQ(InChild([&] { FolderLock second(locked, "results folder"); }), 0);
  // A lock file whose process is gone (it names a PID, holds no flock) is taken over.
  std::ofstream(Path("results/.lock")) << "4194300\n";
  EXPECT_NO_THROW(FolderLock(locked, "results folder"));
}

}  // namespace
}  // namespace mtp
