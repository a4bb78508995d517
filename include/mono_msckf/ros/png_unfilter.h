// The PNG row filters (PNG spec, section 9) undone for 8-bit gray images, one byte per pixel. Each
// pixel was predicted from its decoded left (a), upper (b) and upper-left (c) neighbours, so a row is
// one long dependency chain: decoded a row at a time that chain, not the arithmetic, sets the speed.
// On x86-64 (SSE2) rows are decoded 32 at a time as a wavefront, one row per byte lane: at step t
// lane j decodes column t - j, whose neighbours were all decoded at steps t - 1 and t - 2. About 5x
// faster than the row loop on EuRoC-size frames; rows left over (fewer than 16) and other CPUs use
// the row loop. Both give the same bytes (test_png_gray checks them against libpng).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace mono_msckf {

// Reusable buffers of unfilterPngGray (no allocation after the first image of a size).
struct PngUnfilterScratch {
  std::vector<std::uint8_t> skewed, steps, above;
};

// filtered: height rows of (filter type byte, width bytes), as inflated from the IDAT stream.
// image: height rows of width bytes, stride bytes apart. False on a filter type above 4 (the image
// is then partly written).
bool unfilterPngGray(const std::uint8_t* filtered, std::uint32_t width, std::uint32_t height, std::uint8_t* image,
                     std::size_t stride, PngUnfilterScratch* scratch);
// The same a row at a time on every CPU (the reference of the tests and the benchmark).
bool unfilterPngGrayRows(const std::uint8_t* filtered, std::uint32_t width, std::uint32_t height, std::uint8_t* image,
                         std::size_t stride);

}  // namespace mono_msckf
