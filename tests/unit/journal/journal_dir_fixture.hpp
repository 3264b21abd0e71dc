// JournalDirFixture — a private temporary directory per test (removed after
// it) with the journal file's path, for the journal's unit tests.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace ypsrig::testing {

class JournalDirFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("ypsrig-journal-" + std::string(info->test_suite_name()) + "-" +
            std::to_string(::getpid()) + "-" + info->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string db() const { return (dir_ / "runs.db").string(); }
  std::filesystem::path dir_;
};

}  // namespace ypsrig::testing
