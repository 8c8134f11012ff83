// The structure of a PNG file, checked before libpng (through OpenImageIO)
// decodes it (common.h): libpng reports damage by printing its own
// "libpng error:" line on stderr besides starsim's message, so damaged files
// are refused here first, with one message.
//
// Checked (PNG specification, ISO/IEC 15948): the signature; every chunk's
// length, type and CRC-32; IHDR first, 13 bytes, with a valid size, bit depth
// and colour type; at least one IDAT; IEND last; the concatenated IDAT zlib
// stream complete, and for non-interlaced images exactly height x (1 +
// row bytes) bytes with every row's filter type in 0..4.
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "common.h"

namespace fs = std::filesystem;

namespace starsim::io::detail {

namespace {

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]);
}

// Streams the filtered image data out of the IDAT chunks.
class Inflater {
 public:
  Inflater() {
    if (inflateInit(&z_) != Z_OK) throw std::bad_alloc();
  }
  ~Inflater() { inflateEnd(&z_); }
  Inflater(const Inflater&) = delete;
  Inflater& operator=(const Inflater&) = delete;

  // Feeds compressed bytes; false with `why` on a zlib error. Each output
  // byte at a row start (every `row` bytes when row > 0) must be 0..4.
  bool feed(const unsigned char* data, std::size_t n, std::uint64_t row, std::string& why) {
    z_.next_in = const_cast<unsigned char*>(data);
    z_.avail_in = uInt(n);
    while (z_.avail_in > 0 && !done_) {
      z_.next_out = buf_.data();
      z_.avail_out = uInt(buf_.size());
      const int rc = inflate(&z_, Z_NO_FLUSH);
      const std::size_t got = buf_.size() - z_.avail_out;
      if (row > 0)
        for (; next_ < out_ + got; next_ += row)
          if (buf_[next_ - out_] > 4) {
            why = "row " + std::to_string(next_ / row) + " has filter type " + std::to_string(buf_[next_ - out_]) +
                  " (0..4)";
            return false;
          }
      out_ += got;
      if (rc == Z_STREAM_END) done_ = true;
      else if (rc != Z_OK && rc != Z_BUF_ERROR) {
        why = std::string("the image data is not a valid zlib stream (") + (z_.msg ? z_.msg : "error") + ")";
        return false;
      } else if (rc == Z_BUF_ERROR && got == 0) {
        break;  // needs more input
      }
    }
    return true;
  }
  bool done() const { return done_; }
  std::uint64_t out() const { return out_; }

 private:
  z_stream z_{};
  std::array<unsigned char, 1 << 16> buf_{};
  std::uint64_t out_ = 0, next_ = 0;  // bytes out; where the next row's filter byte is
  bool done_ = false;
};

}  // namespace

void check_png_structure(const fs::path& path) {
  require_readable_file(path);  // missing, a folder, a FIFO: said as for every format
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "cannot read: the file cannot be opened");
  std::error_code ec;
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (ec) fail(path, "cannot read: " + ec.message());
  auto damaged = [&](const std::string& why) { fail(path, "cannot read: not a valid PNG file: " + why); };
  unsigned char sig[8];
  static const unsigned char kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!f.read(reinterpret_cast<char*>(sig), 8) || !std::equal(sig, sig + 8, kSig)) damaged("no PNG signature");

  bool ihdr = false, idat = false, iend = false, idat_ended = false, interlaced = false;
  std::uint64_t row = 0, expected = 0;
  Inflater inflater;
  std::vector<unsigned char> data;
  std::string why;
  for (std::size_t k = 0; !iend; ++k) {
    unsigned char head[8];
    if (!f.read(reinterpret_cast<char*>(head), 8)) damaged("the file ends before IEND (truncated)");
    const std::uint32_t len = be32(head);
    const std::string type(reinterpret_cast<const char*>(head + 4), 4);
    if (len > 0x7fffffffu) damaged("chunk " + std::to_string(k) + " has an impossible length");
    // Never allocate what the file cannot hold (a damaged length would ask for 2 GB).
    if (std::uintmax_t(f.tellg()) + len + 4 > file_size)
      damaged(type + " chunk: the file ends inside it (truncated)");
    for (char c : type)
      if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'))) damaged("chunk " + std::to_string(k) + " has no valid type");
    data.resize(len);
    unsigned char crc[4];
    if ((len && !f.read(reinterpret_cast<char*>(data.data()), std::streamsize(len))) ||
        !f.read(reinterpret_cast<char*>(crc), 4))
      damaged(type + " chunk: the file ends inside it (truncated)");
    uLong c = crc32(0L, head + 4, 4);
    if (len) c = crc32(c, data.data(), uInt(len));
    if (std::uint32_t(c) != be32(crc)) damaged(type + " chunk: CRC error (the file is damaged)");
    if (k == 0) {
      if (type != "IHDR" || len != 13) damaged("the first chunk is not a 13-byte IHDR");
      const std::uint32_t w = be32(data.data()), h = be32(data.data() + 4);
      const int depth = data[8], colour = data[9];
      if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) damaged("IHDR: impossible image size");
      int channels = 0;
      switch (colour) {
        case 0: channels = 1; break;  // grey
        case 2: channels = 3; break;  // RGB
        case 3: channels = 1; break;  // palette
        case 4: channels = 2; break;  // grey + alpha
        case 6: channels = 4; break;  // RGBA
        default: damaged("IHDR: colour type " + std::to_string(colour) + " is not a PNG colour type");
      }
      const bool depth_ok = (depth == 8 || depth == 16 || ((colour == 0 || colour == 3) && (depth == 1 || depth == 2 || depth == 4))) &&
                            !(colour == 3 && depth == 16);
      if (!depth_ok) damaged("IHDR: bit depth " + std::to_string(depth) + " with colour type " + std::to_string(colour));
      if (data[10] != 0 || data[11] != 0 || data[12] > 1) damaged("IHDR: unknown compression, filter or interlace method");
      check_image_size(path, (long long)w, (long long)h, 4.0);
      interlaced = data[12] == 1;
      row = 1 + (std::uint64_t(w) * std::uint64_t(channels) * std::uint64_t(depth) + 7) / 8;
      expected = std::uint64_t(h) * row;
      ihdr = true;
      continue;
    }
    if (type == "IHDR") damaged("a second IHDR chunk");
    if (type == "IDAT") {
      if (idat_ended) damaged("IDAT chunks are not consecutive");
      idat = true;
      if (!inflater.feed(data.data(), len, interlaced ? 0 : row, why)) damaged(why);
      if (!interlaced && inflater.out() > expected) damaged("the image data is longer than the image");
    } else if (idat) {
      idat_ended = true;
    }
    if (type == "IEND") iend = true;
  }
  if (!ihdr || !idat) damaged("no image data (IDAT)");
  if (!inflater.done()) damaged("the image data ends early (truncated zlib stream)");
  if (!interlaced && inflater.out() != expected) damaged("the image data is shorter than the image");
}

}  // namespace starsim::io::detail
