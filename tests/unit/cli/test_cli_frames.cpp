// `ypsrig frames render|peaks` through the real binary: round trip against
// the renderer's true centres, determinism, --elements, and garbage input
// (empty, truncated, wrong length, missing) -> exit 2 with a clear message.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>
#include "support/paths.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kExe = YPSRIG_EXE;
using ypsrig::test::kPaperSensorFile;
constexpr int kRawElements = 3694;
// Peaks of a SNR ~ 200 line: tens of millipixels; 0.1 px flags a wrong line or unit.
constexpr double kRoundTripTolPx = 0.1;

struct CliRun {
  int code = -1;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class FramesCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("ypsrig_frames_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "leds.csv") << "led,X,Y,Z\nL1,30,-20,2000\nL2,-100,50,1800\n";
  }
  void TearDown() override { fs::remove_all(dir_); }

  CliRun run(const std::string& args) const {
    const auto out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string cmd =
        "'" + kExe + "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "'";
    const int status = std::system(cmd.c_str());
    CliRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  CliRun render(const std::string& out, const std::string& extra = "") const {
    return run("frames render --sensor '" + kPaperSensorFile + "' --leds '" + path("leds.csv") +
               "' -o '" + path(out) + "' " + extra);
  }
  CliRun peaks(const std::string& frames, const std::string& extra = "") const {
    return run("frames peaks --sensor '" + kPaperSensorFile + "' '" + path(frames) + "' " + extra);
  }
  static std::vector<std::vector<std::string>> rows(const std::string& csv) {
    std::vector<std::vector<std::string>> out;
    std::istringstream in(csv);
    std::string line;
    while (std::getline(in, line)) {
      std::vector<std::string> cells;
      std::istringstream ls(line);
      std::string c;
      while (std::getline(ls, c, ',')) cells.push_back(c);
      out.push_back(cells);
    }
    return out;
  }

  fs::path dir_;
};

TEST_F(FramesCli, RenderThenPeaksFindsTheTrueCentres) {
  const auto r = render("f.bin", "--seed 7 --truth '" + path("truth.csv") + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  // Two LEDs x three units, one raw line each.
  EXPECT_EQ(fs::file_size(dir_ / "f.bin"), 6u * kRawElements * 2);
  const auto p = peaks("f.bin");
  ASSERT_EQ(p.code, 0) << p.err;
  const auto got = rows(p.out), truth = rows(slurp(dir_ / "truth.csv"));
  ASSERT_EQ(got.size(), 7u);
  ASSERT_EQ(truth.size(), 7u);
  EXPECT_EQ(p.out.substr(0, p.out.find('\n')), "line,u,width_px,peak,snr,status");
  for (std::size_t i = 1; i < got.size(); ++i) {
    ASSERT_EQ(got[i].size(), 6u);
    EXPECT_EQ(got[i][0], truth[i][0]);
    EXPECT_NEAR(std::stod(got[i][1]), std::stod(truth[i][3]), kRoundTripTolPx) << "line " << i;
    EXPECT_EQ(got[i][5], "ok");
  }
}

TEST_F(FramesCli, SameSeedWritesIdenticalFrames) {
  ASSERT_EQ(render("a.bin", "--seed 11").code, 0);
  ASSERT_EQ(render("b.bin", "--seed 11").code, 0);
  ASSERT_EQ(render("c.bin", "--seed 12").code, 0);
  EXPECT_EQ(slurp(dir_ / "a.bin"), slurp(dir_ / "b.bin"));
  EXPECT_NE(slurp(dir_ / "a.bin"), slurp(dir_ / "c.bin"));
}

TEST_F(FramesCli, ElementsOptionReadsLongerLines) {
  ASSERT_EQ(render("f.bin", "--seed 5").code, 0);
  // Append 6 trailing elements to every line, as a board with a longer readout would.
  const std::string in = slurp(dir_ / "f.bin");
  std::string padded;
  for (std::size_t l = 0; l < in.size() / (kRawElements * 2); ++l) {
    padded += in.substr(l * kRawElements * 2, kRawElements * 2);
    padded += std::string(12, '\xea');
  }
  std::ofstream(dir_ / "long.bin", std::ios::binary) << padded;
  const auto a = peaks("f.bin"), b = peaks("long.bin", "--elements 3700");
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(a.out, b.out);
}

TEST_F(FramesCli, EmptyFileIsBadInput) {
  std::ofstream(dir_ / "empty.bin").close();
  const auto r = peaks("empty.bin");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("0 bytes"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("empty.bin"), std::string::npos) << r.err;
}

TEST_F(FramesCli, TruncatedFileIsBadInput) {
  ASSERT_EQ(render("f.bin").code, 0);
  const std::string in = slurp(dir_ / "f.bin");
  std::ofstream(dir_ / "cut.bin", std::ios::binary) << in.substr(0, in.size() - 100);
  const auto r = peaks("cut.bin");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("line 6"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << "no half-written CSV on stdout";
}

TEST_F(FramesCli, WrongLineLengthIsBadInput) {
  // 3648-element lines (a board that strips the dummy elements).
  std::ofstream(dir_ / "short.bin", std::ios::binary) << std::string(3 * 3648 * 2, '\x10');
  const auto r = peaks("short.bin");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("3694-element"), std::string::npos) << r.err;
  // And an --elements too small for the sensor's layout.
  const auto s = peaks("short.bin", "--elements 3648");
  EXPECT_EQ(s.code, 2);
  EXPECT_NE(s.err.find("--elements"), std::string::npos) << s.err;
}

TEST_F(FramesCli, MissingFileIsBadInput) {
  const auto r = peaks("nothing-here.bin");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("nothing-here.bin"), std::string::npos) << r.err;
}

TEST_F(FramesCli, RenderRejectsBadSettingsAndLedFiles) {
  const auto r = render("f.bin", "--integration-ms 0.001");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--integration-ms"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "f.bin"));
  std::ofstream(dir_ / "leds.csv") << "led,X,Y,Z\nL1,30,abc,2000\n";
  const auto b = render("g.bin");
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.err.find("leds.csv:2"), std::string::npos) << b.err;
}

// One LED header everywhere (issue 20): led,X,Y,Z; the old `id` is refused
// with a message that says what to rename, and nothing is written.
TEST_F(FramesCli, RenderWantsTheLedHeaderOfEveryLedFile) {
  std::ofstream(dir_ / "leds.csv") << "id,X,Y,Z\nL1,30,-20,2000\n";
  const auto r = render("h.bin");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("rename the column 'id' to 'led'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "h.bin"));
  std::ofstream(dir_ / "leds.csv") << "led,X,Y,Z\nL1,30,-20,2000,7\n";
  const auto ragged = render("i.bin");
  EXPECT_EQ(ragged.code, 2);
  EXPECT_NE(ragged.err.find("leds.csv:2"), std::string::npos) << ragged.err;
}

}  // namespace
