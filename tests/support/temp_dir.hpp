#pragma once
// A scratch folder of the running test case. ctest runs test cases as separate processes in
// parallel, so every case gets its own folder (process id + suite + case name). The folder is
// removed when its case passes and left in place for inspection when it fails.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace ishot::test {

inline std::filesystem::path temp_dir_of(const ::testing::TestInfo* info) {
  std::string name = "ishot-" + std::to_string(::getpid());
  if (info != nullptr) name += std::string("-") + info->test_suite_name() + "-" + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  return std::filesystem::path(::testing::TempDir()) / name;
}

// Removes a passed case's folder, and at the end of a program that passed the folder made
// outside any case (SetUpTestSuite); installed by the first temp_dir() call.
class TempDirCleaner final : public ::testing::EmptyTestEventListener {
  void OnTestEnd(const ::testing::TestInfo& info) override {
    if (info.result()->Passed()) remove(temp_dir_of(&info));
  }
  void OnTestProgramEnd(const ::testing::UnitTest& unit) override {
    if (unit.Passed()) remove(temp_dir_of(nullptr));
  }
  static void remove(const std::filesystem::path& dir) {
    std::error_code ignored;  // nothing there, or already gone
    std::filesystem::remove_all(dir, ignored);
  }
};

inline std::filesystem::path temp_dir() {
  [[maybe_unused]] static const bool installed = [] {
    ::testing::UnitTest::GetInstance()->listeners().Append(new TempDirCleaner);  // gtest owns it
    return true;
  }();
  const std::filesystem::path dir =
      temp_dir_of(::testing::UnitTest::GetInstance()->current_test_info());
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace ishot::test
