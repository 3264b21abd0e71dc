#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "ypsrig/rig/config/csv.hpp"

namespace ypsrig::rig {
namespace {

using ::testing::HasSubstr;

TEST(Csv, ReadsNumbersAndMissingCells) {
  const auto t = CsvTable::read_string("X,u1,extra\n1.5,nan,zzz\n-2e3,,q\n", "p.csv", {"X", "u1"});
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_DOUBLE_EQ(t.number(0, "X"), 1.5);
  EXPECT_TRUE(std::isnan(t.number(0, "u1", true)));
  EXPECT_TRUE(std::isnan(t.number(1, "u1", true)));
  EXPECT_DOUBLE_EQ(t.number(1, "X"), -2000);
  EXPECT_EQ(t.line_of(1), 3);
}

TEST(Csv, BadCellNamesFileLineAndColumn) {
  const auto t = CsvTable::read_string("X,u1\n1,2\n3,abc\n", "p.csv", {"X", "u1"});
  try {
    t.number(1, "u1", true);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("p.csv:3:2"));
    EXPECT_THAT(e.what(), HasSubstr("'u1'"));
    EXPECT_THAT(e.what(), HasSubstr("got 'abc'"));
  }
}

TEST(Csv, MissingColumnNamesIt) {
  try {
    CsvTable::read_string("X,Y\n1,2\n", "p.csv", {"X", "Y", "Z"});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("p.csv:1"));
    EXPECT_THAT(e.what(), HasSubstr("'Z'"));
  }
}

TEST(Csv, EmptyInputAndBinaryAreErrors) {
  EXPECT_THROW(CsvTable::read_string("", "e.csv", {"X"}), ConfigError);
  EXPECT_THROW(CsvTable::read_string(std::string("X\n1\0\n", 5), "b.csv", {"X"}), ConfigError);
}

TEST(AtomicOutput, NothingIsLeftWhenNotCommitted) {
  const auto dir = std::filesystem::temp_directory_path() / "ypsrig_atomic_test";
  std::filesystem::create_directories(dir);
  const auto path = (dir / "out.csv").string();
  std::filesystem::remove(path);
  {
    AtomicOutput out(path);
    out.stream() << "half";
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  {
    AtomicOutput out(path);
    out.stream() << "whole\n";
    out.commit();
  }
  std::ifstream in(path);
  std::string s;
  std::getline(in, s);
  EXPECT_EQ(s, "whole");
  for (const auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().filename(), "out.csv") << "stray temporary " << e.path();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ypsrig::rig
