#include "mono_msckf/ros/png_gray.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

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

// PNG filter types 0-4 (PNG spec, section 9) for one byte per pixel: each row is predicted from
// the pixel to its left (a), above (b) and above-left (c) of the already decoded image.
bool unfilterRow(int type, const std::uint8_t* in, const std::uint8_t* up, std::uint8_t* out, std::uint32_t width) {
  switch (type) {
    case 0:
      std::memcpy(out, in, width);
      return true;
    case 1: {
      std::uint8_t a = 0;
      for (std::uint32_t x = 0; x < width; ++x) out[x] = a = static_cast<std::uint8_t>(in[x] + a);
      return true;
    }
    case 2:
      if (!up) {
        std::memcpy(out, in, width);
        return true;
      }
      for (std::uint32_t x = 0; x < width; ++x) out[x] = static_cast<std::uint8_t>(in[x] + up[x]);
      return true;
    case 3: {
      unsigned a = 0;
      for (std::uint32_t x = 0; x < width; ++x) {
        a = static_cast<std::uint8_t>(in[x] + ((a + (up ? up[x] : 0u)) >> 1));
        out[x] = static_cast<std::uint8_t>(a);
      }
      return true;
    }
    case 4: {
      if (!up) return unfilterRow(1, in, nullptr, out, width);  // Paeth of the first row is Sub
      int a = 0, c = 0;
      for (std::uint32_t x = 0; x < width; ++x) {
        const int b = up[x];
        // Paeth predictor with p = a + b - c: |p - a| = |b - c|, |p - b| = |a - c|, |p - c| = |a + b - 2c|.
        const int d = a - c, e = b - c;
        const int pa = std::abs(e), pb = std::abs(d), pc = std::abs(d + e);
        int predicted = pb <= pc ? b : c;
        predicted = (pa <= pb && pa <= pc) ? a : predicted;
        a = static_cast<std::uint8_t>(in[x] + predicted);
        out[x] = static_cast<std::uint8_t>(a);
        c = b;
      }
      return true;
    }
    default:
      return false;
  }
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
  for (std::uint32_t y = 0; y < height; ++y) {
    const std::uint8_t* row = filtered_.data() + y * row_bytes;
    if (!unfilterRow(row[0], row + 1, y > 0 ? image.ptr<std::uint8_t>(y - 1) : nullptr, image.ptr<std::uint8_t>(y),
                     width))
      return false;
  }
  *gray = image;
  return true;
#endif
}

}  // namespace mono_msckf
