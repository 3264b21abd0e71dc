// The HTML report of a failing run in headless Chromium: the screenshot shows
// the page with its verdict and plots (decoded here, not just "a file
// exists"), and printing gives a PDF of at least one A4 page.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <set>

#include "../unit/reports/report_test_util.hpp"
#include "sample_records.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {
namespace {

namespace fs = std::filesystem;
const char* kChromium = "/usr/bin/chromium";
// Bounds the browser: a hung Chromium fails the test instead of the CI job.
const char* kTimeout = "timeout 60 ";

struct Image {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint32_t> rgb;  // 0xRRGGBB per pixel
};

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) |
         p[3];
}

// A minimal PNG reader: 8-bit RGB or RGBA, not interlaced (what Chromium writes).
std::optional<Image> read_png(const std::string& bytes, std::string& why) {
  const auto* d = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 33 || bytes.compare(1, 3, "PNG") != 0) return why = "not a PNG", std::nullopt;
  Image img;
  int channels = 0;
  std::string idat;
  for (std::size_t at = 8; at + 12 <= bytes.size();) {
    const std::uint32_t len = be32(d + at);
    const std::string type = bytes.substr(at + 4, 4);
    const unsigned char* body = d + at + 8;
    if (type == "IHDR") {
      img.width = be32(body);
      img.height = be32(body + 4);
      if (body[8] != 8 || (body[9] != 2 && body[9] != 6) || body[12] != 0)
        return why = "unsupported PNG format", std::nullopt;
      channels = body[9] == 6 ? 4 : 3;
    } else if (type == "IDAT") {
      idat.append(reinterpret_cast<const char*>(body), len);
    }
    at += 12 + len;
  }
  if (channels == 0) return why = "no IHDR", std::nullopt;
  const std::size_t stride = std::size_t(img.width) * channels;
  std::vector<unsigned char> raw((stride + 1) * img.height);
  uLongf raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) !=
          Z_OK ||
      raw_len != raw.size())
    return why = "bad IDAT", std::nullopt;
  std::vector<unsigned char> prev(stride, 0), cur(stride);
  img.rgb.reserve(std::size_t(img.width) * img.height);
  for (std::uint32_t y = 0; y < img.height; ++y) {
    const unsigned char* row = raw.data() + y * (stride + 1);
    const int filter = row[0];
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= std::size_t(channels) ? cur[i - channels] : 0;
      const int b = prev[i];
      const int c = i >= std::size_t(channels) ? prev[i - channels] : 0;
      int pred = 0;
      switch (filter) {
        case 1:
          pred = a;
          break;
        case 2:
          pred = b;
          break;
        case 3:
          pred = (a + b) / 2;
          break;
        case 4: {
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          pred = (pa <= pb && pa <= pc) ? a : pb <= pc ? b : c;
          break;
        }
        default:
          break;
      }
      cur[i] = static_cast<unsigned char>(row[1 + i] + pred);
    }
    for (std::uint32_t x = 0; x < img.width; ++x) {
      const unsigned char* px = cur.data() + std::size_t(x) * channels;
      img.rgb.push_back((std::uint32_t(px[0]) << 16) | (std::uint32_t(px[1]) << 8) | px[2]);
    }
    std::swap(prev, cur);
  }
  return img;
}

// Colours of the report's CSS: the FAIL verdict badge and the plots' series.
bool near(std::uint32_t c, std::uint32_t ref) {
  constexpr int kTol = 24;  // anti-aliasing and colour management shift a few levels
  for (int s : {16, 8, 0})
    if (std::abs(int((c >> s) & 0xff) - int((ref >> s) & 0xff)) > kTol) return false;
  return true;
}

class HtmlInChromium : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::access(kChromium, X_OK) != 0) GTEST_SKIP() << kChromium << " not installed";
    dir_ = fs::temp_directory_path() / ("ypsrig-html-" + std::to_string(::getpid()));
    fs::create_directories(dir_ / "profile");
    html_ = dir_ / "report.html";
    testing::write_file(html_, to_html(testing::sample_record(testing::Kind::kFailing)));
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  std::string chromium(const std::string& action) {
    return std::string(kTimeout) + kChromium +
           " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
           " --disable-background-networking --disable-component-update --disable-sync"
           " --hide-scrollbars --user-data-dir=" +
           (dir_ / "profile").string() + " " + action + " file://" + html_.string();
  }
  fs::path dir_, html_;
};

TEST_F(HtmlInChromium, ScreenshotOfAFailingRunShowsVerdictAndPlots) {
  const fs::path png = dir_ / "shot.png";
  const auto r =
      testing::run_command(chromium("--screenshot=" + png.string() + " --window-size=1240,1754"));
  ASSERT_TRUE(fs::exists(png)) << r.output;
  std::string why;
  const auto img = read_png(testing::slurp(png), why);
  ASSERT_TRUE(img) << why;
  EXPECT_EQ(img->width, 1240u);
  std::set<std::uint32_t> colours;
  std::size_t not_white = 0, red = 0, blue = 0;
  for (std::uint32_t c : img->rgb) {
    colours.insert(c);
    not_white += c != 0xffffff;
    red += near(c, 0xc62828);
    blue += near(c, 0x1f5fa8);
  }
  // A blank or error page has a handful of colours and almost no ink.
  EXPECT_GT(colours.size(), 50u);
  EXPECT_GT(not_white, img->rgb.size() / 50);
  EXPECT_GT(red, 500u) << "no FAIL verdict badge";
  EXPECT_GT(blue, 500u) << "no plot series";
}

TEST_F(HtmlInChromium, PrintsToA4PdfWithoutTheBrowsersHeaderAndFooter) {
  if (::access("/usr/bin/pdfinfo", X_OK) != 0 || ::access("/usr/bin/pdftotext", X_OK) != 0)
    GTEST_SKIP() << "pdfinfo/pdftotext (poppler-utils) missing";
  const fs::path pdf = dir_ / "report.pdf";
  // Printed as a user prints it: without --no-pdf-header-footer, Chromium puts
  // the date, title, URL and page numbers in the page margin; the report's
  // @page margin 0 leaves it no room.
  const auto r = testing::run_command(chromium("--print-to-pdf=" + pdf.string()));
  ASSERT_TRUE(fs::exists(pdf)) << r.output;
  const auto info = testing::run_command("pdfinfo " + pdf.string());
  ASSERT_EQ(info.code, 0) << info.output;
  const auto at = info.output.find("Pages:");
  ASSERT_NE(at, std::string::npos) << info.output;
  EXPECT_GE(std::stoi(info.output.substr(at + 6)), 1);
  // A4 is 595 x 842 pt.
  EXPECT_NE(info.output.find("(A4)"), std::string::npos) << info.output;
  const auto text = testing::run_command("pdftotext " + pdf.string() + " -");
  ASSERT_EQ(text.code, 0) << text.output;
  EXPECT_NE(text.output.find("YPS-0002"), std::string::npos) << "the report itself is printed";
  EXPECT_EQ(text.output.find("file://"), std::string::npos) << "the browser's footer (URL)";
  EXPECT_EQ(text.output.find("report.html"), std::string::npos) << text.output.substr(0, 400);
}

}  // namespace
}  // namespace ypsrig::reports
