// The tests' temporary folders: one fresh folder per test under the system's temporary folder,
// named after the process and the running test (tests of one binary may run in parallel
// processes), removed with everything in it when the TempDir goes.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace mtp::test {

class TempDir {
 public:
  // <tmp>/mtp_<prefix>_<pid>[_<test name>] (the running test's name unless `per_test` is false,
  // for a folder a whole binary shares), emptied if it exists.
  explicit TempDir(const std::string& prefix, bool per_test = true) {
    const auto* test = per_test ? ::testing::UnitTest::GetInstance()->current_test_info() : nullptr;
    path_ = std::filesystem::temp_directory_path() /
            ("mtp_" + prefix + "_" + std::to_string(::getpid()) +
             (test ? std::string("_") + test->name() : std::string()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // A file or folder inside it.
  std::string Path(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace mtp::test
