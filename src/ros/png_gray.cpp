#include "mono_msckf/ros/png_gray.h"

#include <cstdio>
#include <cstring>

#include "mono_msckf/ros/png_unfilter.h"

#ifdef MONO_MSCKF_HAVE_LIBDEFLATE
#include <libdeflate.h>
#endif

namespace mono_msckf {
namespace {

constexpr std::uint8_t kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
// Larger images are left to cv::imread (and are no camera this runner expects).
constexpr std::uint32_t kMaxSide = 1u << 14;

std::uint32_t bigEndian32(const std::uint8_t* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

bool chunkIs(const std::uint8_t* type, const char* name) { return std::memcmp(type, name, 4) == 0; }

// Ancillary chunks that would make a decoder present other pixel values (transparency, gamma,
// significant bits, colour management): refused, cv::imread decides what they mean.
bool changesPixels(const std::uint8_t* type) {
  for (const char* name : {"tRNS", "gAMA", "sBIT", "sRGB", "iCCP", "cHRM"})
    if (chunkIs(type, name)) return true;
  return false;
}

}  // namespace

#ifdef MONO_MSCKF_HAVE_LIBDEFLATE
PngGrayDecoder::PngGrayDecoder() : inflater_(libdeflate_alloc_decompressor()) {}
PngGrayDecoder::~PngGrayDecoder() { libdeflate_free_decompressor(static_cast<libdeflate_decompressor*>(inflater_)); }
bool PngGrayDecoder::available() { return true; }
#else
PngGrayDecoder::PngGrayDecoder() = default;
PngGrayDecoder::~PngGrayDecoder() = default;
bool PngGrayDecoder::available() { return false; }
#endif

bool PngGrayDecoder::decodeFile(const std::string& path, cv::Mat* gray) {
  if (!inflater_) return false;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  bool ok = std::fseek(f, 0, SEEK_END) == 0;
  const long size = ok ? std::ftell(f) : -1;
  ok = ok && size > 0 && std::fseek(f, 0, SEEK_SET) == 0;
  if (ok) {
    file_.resize(static_cast<std::size_t>(size));
    ok = std::fread(file_.data(), 1, file_.size(), f) == file_.size();
  }
  std::fclose(f);
  return ok && decode(file_.data(), file_.size(), gray);
}

bool PngGrayDecoder::decode(const std::uint8_t* data, std::size_t size, cv::Mat* gray) {
#ifndef MONO_MSCKF_HAVE_LIBDEFLATE
  (void)data;
  (void)size;
  (void)gray;
  return false;
#else
  if (!inflater_ || size < 8 + 25 || std::memcmp(data, kSignature, 8) != 0) return false;
  // IHDR first: 8-bit gray (colour type 0), deflate, standard filters, not interlaced.
  std::size_t pos = 8;
  if (bigEndian32(data + pos) != 13 || !chunkIs(data + pos + 4, "IHDR")) return false;
  const std::uint8_t* ihdr = data + pos + 8;
  const std::uint32_t width = bigEndian32(ihdr), height = bigEndian32(ihdr + 4);
  if (width == 0 || height == 0 || width > kMaxSide || height > kMaxSide) return false;
  if (ihdr[8] != 8 || ihdr[9] != 0 || ihdr[10] != 0 || ihdr[11] != 0 || ihdr[12] != 0) return false;
  pos += 12 + 13;

  // The zlib stream of the IDAT chunks (one piece, or concatenated).
  const std::uint8_t* stream = nullptr;
  std::size_t stream_size = 0;
  int idat_chunks = 0;
  bool ended = false;
  while (!ended) {
    if (pos + 12 > size) return false;
    const std::uint32_t len = bigEndian32(data + pos);
    const std::uint8_t* type = data + pos + 4;
    if (len > size - pos - 12) return false;
    const std::uint8_t* body = data + pos + 8;
    if (chunkIs(type, "IDAT")) {
      if (idat_chunks == 1) idat_.assign(stream, stream + stream_size);
      if (idat_chunks >= 1) idat_.insert(idat_.end(), body, body + len);
      stream = body;
      stream_size = len;
      ++idat_chunks;
    } else if (chunkIs(type, "IEND")) {
      ended = true;
    } else if ((type[0] & 0x20) == 0 || changesPixels(type)) {
      return false;  // a critical chunk (PLTE, a second IHDR, ...) or a pixel-changing ancillary one
    }
    pos += 12 + len;
  }
  if (idat_chunks == 0) return false;
  if (idat_chunks > 1) {
    stream = idat_.data();
    stream_size = idat_.size();
  }

  const std::size_t row_bytes = std::size_t(width) + 1;  // the filter-type byte, then the pixels
  filtered_.resize(row_bytes * height);
  std::size_t produced = 0;
  if (libdeflate_zlib_decompress(static_cast<libdeflate_decompressor*>(inflater_), stream, stream_size,
                                 filtered_.data(), filtered_.size(), &produced) != LIBDEFLATE_SUCCESS ||
      produced != filtered_.size())
    return false;

  cv::Mat image(static_cast<int>(height), static_cast<int>(width), CV_8UC1);
  if (!unfilterPngGray(filtered_.data(), width, height, image.ptr<std::uint8_t>(0), image.step[0], &unfilter_))
    return false;
  *gray = image;
  return true;
#endif
}

}  // namespace mono_msckf
