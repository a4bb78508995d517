// PngGrayDecoder (the offline runner's PNG path for ASL folders) against libpng through cv::imdecode:
// byte-identical images on the real EuRoC frames and on PNGs written here with every filter type,
// odd sizes and split IDAT chunks; refusal (and the image left alone) for everything it does not
// decode itself. The wavefront unfilter against the row loop on random filtered data.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mono_msckf/ros/png_gray.h"
#include "mono_msckf/ros/png_unfilter.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

#ifdef MONO_MSCKF_HAVE_LIBDEFLATE
#include <libdeflate.h>
#endif

using namespace mono_msckf;

namespace {

bool sameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

cv::Mat imdecodeGray(const std::vector<std::uint8_t>& bytes) { return cv::imdecode(bytes, cv::IMREAD_GRAYSCALE); }

#ifdef MONO_MSCKF_HAVE_LIBDEFLATE
void put32(std::vector<std::uint8_t>* out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out->push_back(static_cast<std::uint8_t>(v >> s));
}

void putChunk(std::vector<std::uint8_t>* out, const char* type, const std::vector<std::uint8_t>& body) {
  put32(out, static_cast<std::uint32_t>(body.size()));
  std::vector<std::uint8_t> typed(type, type + 4);
  typed.insert(typed.end(), body.begin(), body.end());
  out->insert(out->end(), typed.begin(), typed.end());
  put32(out, libdeflate_crc32(0, typed.data(), typed.size()));
}

// The forward PNG filters for one byte per pixel (the decoder under test implements the inverse).
std::uint8_t predictor(int type, int a, int b, int c) {
  switch (type) {
    case 1: return static_cast<std::uint8_t>(a);
    case 2: return static_cast<std::uint8_t>(b);
    case 3: return static_cast<std::uint8_t>((a + b) / 2);
    case 4: {
      const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
      return static_cast<std::uint8_t>(pa <= pb && pa <= pc ? a : (pb <= pc ? b : c));
    }
    default: return 0;
  }
}

// An 8-bit gray PNG of img, row y filtered with filter_of_row(y), the zlib stream cut into IDAT
// chunks of idat_size bytes, extra ancillary chunks before the first IDAT.
template <class FilterOfRow>
std::vector<std::uint8_t> writePng(const cv::Mat& img, FilterOfRow filter_of_row, std::size_t idat_size,
                                   const std::vector<std::pair<std::string, std::vector<std::uint8_t>>>& extra = {}) {
  std::vector<std::uint8_t> raw;
  for (int y = 0; y < img.rows; ++y) {
    const int type = filter_of_row(y);
    raw.push_back(static_cast<std::uint8_t>(type));
    for (int x = 0; x < img.cols; ++x) {
      const int a = x > 0 ? img.at<std::uint8_t>(y, x - 1) : 0, b = y > 0 ? img.at<std::uint8_t>(y - 1, x) : 0;
      const int c = x > 0 && y > 0 ? img.at<std::uint8_t>(y - 1, x - 1) : 0;
      raw.push_back(static_cast<std::uint8_t>(img.at<std::uint8_t>(y, x) - predictor(type, a, b, c)));
    }
  }
  libdeflate_compressor* comp = libdeflate_alloc_compressor(6);
  std::vector<std::uint8_t> z(libdeflate_zlib_compress_bound(comp, raw.size()));
  z.resize(libdeflate_zlib_compress(comp, raw.data(), raw.size(), z.data(), z.size()));
  libdeflate_free_compressor(comp);

  std::vector<std::uint8_t> png = {137, 80, 78, 71, 13, 10, 26, 10};
  std::vector<std::uint8_t> ihdr;
  put32(&ihdr, static_cast<std::uint32_t>(img.cols));
  put32(&ihdr, static_cast<std::uint32_t>(img.rows));
  ihdr.insert(ihdr.end(), {8, 0, 0, 0, 0});
  putChunk(&png, "IHDR", ihdr);
  for (const auto& e : extra) putChunk(&png, e.first.c_str(), e.second);
  for (std::size_t i = 0; i < z.size(); i += idat_size)
    putChunk(&png, "IDAT", std::vector<std::uint8_t>(z.begin() + i, z.begin() + std::min(z.size(), i + idat_size)));
  putChunk(&png, "IEND", {});
  return png;
}
#endif

}  // namespace

TEST(PngGray, RealEurocFramesDecodeAsLibpngDecodesThem) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  if (!PngGrayDecoder::available()) GTEST_SKIP() << "built without libdeflate: cv::imread decodes every PNG";
  const std::string dir = test::eurocMavDir() + "/cam0/data/";
  std::vector<cv::String> files;
  cv::glob(dir + "*.png", files);
  ASSERT_GE(files.size(), 90u);
  PngGrayDecoder decoder;
  for (const std::string& f : files) {
    cv::Mat mine;
    ASSERT_TRUE(decoder.decodeFile(f, &mine)) << f;
    ASSERT_TRUE(sameImage(mine, cv::imread(f, cv::IMREAD_GRAYSCALE))) << f;
  }
}

// Every row count around the wavefront's blocks of 32 and 16 rows, widths around a vector, an image
// inside a wider buffer, rows of one filter type and of random ones: the same bytes as the row loop.
TEST(PngUnfilter, WavefrontGivesTheBytesOfTheRowLoop) {
  std::mt19937 rng(11);
  PngUnfilterScratch scratch;
  int cases = 0;
  for (const std::uint32_t width : {1u, 2u, 15u, 16u, 17u, 100u, 752u})
    for (const std::uint32_t height : {1u, 15u, 16u, 17u, 31u, 32u, 33u, 48u, 49u, 64u, 65u, 480u})
      for (int fixed = 0; fixed <= 5; ++fixed) {  // 0-4: one filter for every row; 5: a random one per row
        std::vector<std::uint8_t> filtered((width + 1) * std::size_t(height));
        for (std::uint32_t y = 0; y < height; ++y) {
          std::uint8_t* row = &filtered[y * (width + 1)];
          row[0] = static_cast<std::uint8_t>(fixed < 5 ? fixed : rng() % 5);
          for (std::uint32_t x = 1; x <= width; ++x) row[x] = static_cast<std::uint8_t>(rng());
        }
        const std::size_t stride = width + 7;
        std::vector<std::uint8_t> rows(stride * height, 0xAB), wave(stride * height, 0xAB);
        ASSERT_TRUE(unfilterPngGrayRows(filtered.data(), width, height, rows.data(), stride));
        ASSERT_TRUE(unfilterPngGray(filtered.data(), width, height, wave.data(), stride, &scratch));
        ASSERT_EQ(rows, wave) << width << "x" << height << " filter " << fixed;  // the padding untouched too
        ++cases;
      }
  EXPECT_EQ(cases, 7 * 12 * 6);
  // A filter type above 4 anywhere (inside a wavefront block or in the rows after them) is refused.
  for (const std::uint32_t bad_row : {5u, 40u, 70u}) {
    std::vector<std::uint8_t> filtered(33 * 72, 0);
    filtered[bad_row * 33] = 5;
    std::vector<std::uint8_t> image(32 * 72);
    EXPECT_FALSE(unfilterPngGray(filtered.data(), 32, 72, image.data(), 32, &scratch)) << bad_row;
    EXPECT_FALSE(unfilterPngGrayRows(filtered.data(), 32, 72, image.data(), 32)) << bad_row;
  }
}

#ifdef MONO_MSCKF_HAVE_LIBDEFLATE
TEST(PngGray, EveryFilterTypeSizeAndChunkingDecodesAsLibpngDoes) {
  std::mt19937 rng(7);
  PngGrayDecoder decoder;
  int cases = 0;
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(7, 1), cv::Size(1, 9), cv::Size(5, 3), cv::Size(33, 17),
                              cv::Size(1, 33), cv::Size(3, 49), cv::Size(40, 50), cv::Size(752, 480)}) {
    cv::Mat noise(size, CV_8UC1), ramp(size, CV_8UC1);
    cv::randu(noise, 0, 256);
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) ramp.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(3 * x + 7 * y);
    for (const cv::Mat& img : {noise, ramp}) {
      for (int fixed = 0; fixed <= 5; ++fixed) {  // 0-4: one filter for every row; 5: a random one per row
        std::vector<int> types(static_cast<std::size_t>(size.height));
        for (int& t : types) t = fixed < 5 ? fixed : static_cast<int>(rng() % 5);
        for (const std::size_t idat : {std::size_t(1) << 20, std::size_t(97), std::size_t(1)}) {
          if (idat == 1 && size.area() > 1000) continue;  // a chunk per byte: small images only
          const std::vector<std::uint8_t> png = writePng(img, [&](int y) { return types[static_cast<std::size_t>(y)]; }, idat);
          const cv::Mat reference = imdecodeGray(png);
          ASSERT_TRUE(sameImage(reference, img)) << "the test's own writer is wrong: " << size << " filter " << fixed;
          cv::Mat mine;
          ASSERT_TRUE(decoder.decode(png.data(), png.size(), &mine)) << size << " filter " << fixed << " idat " << idat;
          ASSERT_TRUE(sameImage(mine, reference)) << size << " filter " << fixed << " idat " << idat;
          ++cases;
        }
      }
    }
  }
  EXPECT_GE(cases, 150);
  // OpenCV's own PNG writer at every compression level and strategy (its filter choice).
  cv::Mat img(480, 752, CV_8UC1);
  cv::randu(img, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
  for (int level = 0; level <= 9; level += 3)
    for (const int strategy : {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED,
                               cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY, cv::IMWRITE_PNG_STRATEGY_RLE,
                               cv::IMWRITE_PNG_STRATEGY_FIXED}) {
      std::vector<std::uint8_t> png;
      ASSERT_TRUE(cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy}));
      cv::Mat mine;
      ASSERT_TRUE(decoder.decode(png.data(), png.size(), &mine)) << "level " << level << " strategy " << strategy;
      EXPECT_TRUE(sameImage(mine, img)) << "level " << level << " strategy " << strategy;
    }
}

TEST(PngGray, RefusesWhatItDoesNotDecodeAndLeavesTheImageAlone) {
  PngGrayDecoder decoder;
  cv::Mat img(24, 40, CV_8UC1);
  cv::randu(img, 0, 256);
  const auto sub = [](int) { return 1; };
  const std::vector<std::uint8_t> good = writePng(img, sub, 1 << 20);
  const cv::Mat untouched(2, 2, CV_8UC1, cv::Scalar(42));
  auto refuses = [&](std::vector<std::uint8_t> bytes, const std::string& what) {
    cv::Mat out = untouched.clone();
    EXPECT_FALSE(decoder.decode(bytes.data(), bytes.size(), &out)) << what;
    EXPECT_TRUE(sameImage(out, untouched)) << what << ": the image was changed";
  };
  {
    cv::Mat out;
    ASSERT_TRUE(decoder.decode(good.data(), good.size(), &out));
    EXPECT_TRUE(sameImage(out, img));
  }
  for (std::size_t cut : {std::size_t(0), std::size_t(8), std::size_t(30), good.size() / 2, good.size() - 13})
    refuses(std::vector<std::uint8_t>(good.begin(), good.begin() + cut), "truncated to " + std::to_string(cut) + " bytes");
  std::vector<std::uint8_t> bad_sig = good;
  bad_sig[1] = 'Q';
  refuses(bad_sig, "bad signature");
  std::vector<std::uint8_t> bad_zlib = good;
  bad_zlib[33 + 8 + 10] ^= 0xFF;  // inside the first IDAT's deflate data
  refuses(bad_zlib, "damaged deflate stream");
  std::vector<std::uint8_t> bad_filter = writePng(img, [](int y) { return y == 3 ? 5 : 0; }, 1 << 20);
  refuses(bad_filter, "filter type 5");
  refuses(writePng(img, sub, 1 << 20, {{"gAMA", {0, 0, 177, 143}}}), "gamma chunk");
  refuses(writePng(img, sub, 1 << 20, {{"tRNS", {0, 7}}}), "transparency chunk");
  refuses(writePng(img, sub, 1 << 20, {{"PLTE", {1, 2, 3}}}), "palette chunk");
  // Ancillary chunks that do not change pixels are skipped.
  {
    const std::vector<std::uint8_t> text = writePng(img, sub, 1 << 20, {{"tEXt", {'a', 0, 'b'}}});
    cv::Mat out;
    EXPECT_TRUE(decoder.decode(text.data(), text.size(), &out));
    EXPECT_TRUE(sameImage(out, img));
  }
  std::vector<std::uint8_t> colour, deep;
  cv::Mat bgr(24, 40, CV_8UC3, cv::Scalar(10, 200, 30)), gray16(24, 40, CV_16UC1, cv::Scalar(4000));
  ASSERT_TRUE(cv::imencode(".png", bgr, colour));
  ASSERT_TRUE(cv::imencode(".png", gray16, deep));
  refuses(colour, "colour PNG");
  refuses(deep, "16-bit PNG");
  cv::Mat out = untouched.clone();
  EXPECT_FALSE(decoder.decodeFile("/nonexistent/frame.png", &out));
  EXPECT_TRUE(sameImage(out, untouched));
}
#endif
