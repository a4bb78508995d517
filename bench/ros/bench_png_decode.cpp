// PNG decoding of ASL-folder frames (ros/png_gray.h, ros/png_unfilter.h): cv::imread against
// PngGrayDecoder per frame, and the unfilter stage alone, the row loop against the wavefront.
// Frames: the real EuRoC frames of ../shared/data, or every PNG of the folder given as argument.
//   bench_png_decode [FOLDER_OF_PNGS]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../bench_timer.h"
#include "mono_msckf/ros/png_gray.h"
#include "mono_msckf/ros/png_unfilter.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

// The image filtered as the EuRoC and simulator PNGs mostly are: rows alternating Average (3) and
// Paeth (4), the filter types of 479 of a render's 480 rows.
void filterLikeTheFrames(const cv::Mat& img, std::vector<std::uint8_t>* filtered) {
  const int w = img.cols;
  std::vector<std::uint8_t>& out = *filtered;
  out.clear();
  for (int y = 0; y < img.rows; ++y) {
    const int type = y % 2 ? 4 : 3;
    out.push_back(static_cast<std::uint8_t>(type));
    for (int x = 0; x < w; ++x) {
      const int a = x > 0 ? img.at<std::uint8_t>(y, x - 1) : 0, b = y > 0 ? img.at<std::uint8_t>(y - 1, x) : 0;
      const int c = x > 0 && y > 0 ? img.at<std::uint8_t>(y - 1, x - 1) : 0;
      int p = (a + b) / 2;
      if (type == 4) {
        const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
        p = pa <= pb && pa <= pc ? a : (pb <= pc ? b : c);
      }
      out.push_back(static_cast<std::uint8_t>(img.at<std::uint8_t>(y, x) - p));
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string folder = argc > 1 ? argv[1] : test::sharedDataDir() + "/euroc/V1_01_easy_first5s/mav0/cam0/data";
  std::vector<cv::String> files;
  cv::glob(folder + "/*.png", files, false);
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::printf("bench_png_decode: no PNG in %s\n", folder.c_str());
    return 1;
  }
  std::printf("bench_png_decode: %zu frames of %s%s\n", files.size(), folder.c_str(),
              PngGrayDecoder::available() ? "" : " (built without libdeflate: PngGrayDecoder refuses)");
  PngGrayDecoder decoder;
  PngUnfilterScratch scratch;
  std::vector<double> imread_ms, decoder_ms, rows_ms, wave_ms;
  int mismatches = 0;
  // Reused across frames, as the decoder reuses its own: the timings are not of first-touch page faults.
  std::vector<std::uint8_t> filtered;
  cv::Mat a, b;
  for (const auto& f : files) {
    double t0 = bench::nowUs();
    const cv::Mat reference = cv::imread(f, cv::IMREAD_GRAYSCALE);
    imread_ms.push_back((bench::nowUs() - t0) / 1000.0);
    cv::Mat mine;
    t0 = bench::nowUs();
    const bool decoded = decoder.decodeFile(f, &mine);
    if (decoded) decoder_ms.push_back((bench::nowUs() - t0) / 1000.0);
    if (decoded && cv::countNonZero(mine != reference) != 0) ++mismatches;
    if (reference.empty()) continue;
    filterLikeTheFrames(reference, &filtered);
    a.create(reference.size(), CV_8UC1);
    b.create(reference.size(), CV_8UC1);
    const auto w = static_cast<std::uint32_t>(reference.cols), h = static_cast<std::uint32_t>(reference.rows);
    t0 = bench::nowUs();
    unfilterPngGrayRows(filtered.data(), w, h, a.data, a.step[0]);
    rows_ms.push_back((bench::nowUs() - t0) / 1000.0);
    t0 = bench::nowUs();
    unfilterPngGray(filtered.data(), w, h, b.data, b.step[0], &scratch);
    wave_ms.push_back((bench::nowUs() - t0) / 1000.0);
    if (cv::countNonZero(a != reference) != 0 || cv::countNonZero(b != reference) != 0) ++mismatches;
  }
  bench::printRow("cv::imread (libpng)", imread_ms, "ms");
  bench::printRow("PngGrayDecoder::decodeFile", decoder_ms, "ms");
  bench::printRow("unfilter: row loop", rows_ms, "ms");
  bench::printRow("unfilter: wavefront", wave_ms, "ms");
  std::printf("images differing from libpng's: %d\n", mismatches);
  return mismatches == 0 ? 0 : 1;
}
