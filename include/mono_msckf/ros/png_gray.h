// Fast decoding of the PNGs of an ASL folder for the offline runner. EuRoC's and scripts/simulate's
// frames are 8-bit gray, non-interlaced PNGs; decoding them with cv::imread (libpng + zlib) took
// about a quarter of the offline runner's CPU time. PngGrayDecoder reads exactly that format with
// libdeflate's zlib inflater and its own unfilter (ros/png_unfilter.h), and refuses everything else
// (colour, 16 bit, palette, interlaced, transparency, damaged files): the caller then falls back to
// cv::imread, which decodes or reports it. The image is the same, byte for byte, as cv::imread(IMREAD_GRAYSCALE)'s.
// Without libdeflate at build time (MONO_MSCKF_HAVE_LIBDEFLATE unset) available() is false and
// decode() always refuses.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mono_msckf/ros/png_unfilter.h"

namespace mono_msckf {

class PngGrayDecoder {
 public:
  PngGrayDecoder();
  ~PngGrayDecoder();
  PngGrayDecoder(const PngGrayDecoder&) = delete;
  PngGrayDecoder& operator=(const PngGrayDecoder&) = delete;

  static bool available();
  // The file's image into *gray (CV_8UC1); false, *gray untouched, when the file is not an 8-bit
  // gray non-interlaced PNG that decodes cleanly.
  bool decodeFile(const std::string& path, cv::Mat* gray);
  // The same from the file's bytes.
  bool decode(const std::uint8_t* data, std::size_t size, cv::Mat* gray);

 private:
  void* inflater_ = nullptr;  // libdeflate_decompressor
  std::vector<std::uint8_t> file_, idat_, filtered_;
  PngUnfilterScratch unfilter_;
};

}  // namespace mono_msckf
