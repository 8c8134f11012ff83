// PNG writer (png.h) with zlib, without OpenImageIO: a PNG-only process never
// loads the image plugin, and the image data is compressed in parallel.
//
// Layout (PNG 1.2, ISO/IEC 15948): signature, IHDR (grey, 8 or 16 bit), one
// tEXt chunk per "starsim:*" attribute (iTXt when the value is not ASCII),
// one IDAT, IEND. Every row has filter type 0 (none): on noisy frames the
// filters gain little, and adaptive filtering is most of a PNG encoder's time.
// Compression: deflate level 1 (zlib), in independent blocks of 64 rows, each
// ended with a full flush (as pigz does: Adler, "pigz", 2007), so the blocks are
// compressed in parallel and the bytes do not depend on the thread count;
// Adler-32 combined in block order.
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "common.h"
#include "starsim/core/parallel.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/png.h"

namespace starsim::io {

namespace {

namespace fs = std::filesystem;

void put32(std::vector<unsigned char>& o, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) o.push_back(static_cast<unsigned char>(v >> s));
}

void chunk(std::vector<unsigned char>& o, const char type[4], const unsigned char* data, std::size_t n) {
  put32(o, std::uint32_t(n));
  const std::size_t start = o.size();
  o.insert(o.end(), type, type + 4);
  o.insert(o.end(), data, data + n);
  put32(o, std::uint32_t(crc32(0L, o.data() + start, uInt(o.size() - start))));
}

void text_chunk(const fs::path& p, std::vector<unsigned char>& o, const std::string& key, const std::string& value) {
  if (key.empty() || key.size() > 79) detail::fail(p, "cannot write: PNG text key '" + key + "' is not 1-79 bytes");
  const bool ascii = std::all_of(value.begin(), value.end(), [](char c) { return static_cast<unsigned char>(c) < 0x80; });
  std::vector<unsigned char> b(key.begin(), key.end());
  b.push_back(0);
  if (!ascii) {  // iTXt: not compressed, no language tag, no translated keyword, UTF-8 text
    const unsigned char flags[4] = {0, 0, 0, 0};
    b.insert(b.end(), flags, flags + 4);
  }
  b.insert(b.end(), value.begin(), value.end());
  chunk(o, ascii ? "tEXt" : "iTXt", b.data(), b.size());
}

// Raw deflate of one block of filtered rows; `last` ends the stream.
std::vector<unsigned char> deflate_block(const unsigned char* in, std::size_t n, bool last) {
  z_stream z{};
  if (deflateInit2(&z, 1, Z_DEFLATED, -15, 9, Z_DEFAULT_STRATEGY) != Z_OK) throw std::bad_alloc();
  std::vector<unsigned char> out(deflateBound(&z, uLong(n)) + 16);
  z.next_in = const_cast<unsigned char*>(in);
  z.avail_in = uInt(n);
  z.next_out = out.data();
  z.avail_out = uInt(out.size());
  const int rc = deflate(&z, last ? Z_FINISH : Z_FULL_FLUSH);
  const std::size_t used = out.size() - z.avail_out;
  deflateEnd(&z);
  if (rc != (last ? Z_STREAM_END : Z_OK)) throw std::runtime_error("zlib deflate failed");
  out.resize(used);
  return out;
}

}  // namespace

void write_png(const fs::path& path, const ImageF& image, const FrameMeta& meta) {
  detail::check_adc_bits(path, meta.adc_bits);
  if (meta.adc_bits == 0)
    detail::fail(path, "PNG stores integer DN but this frame is float data (adc_bits = 0); write EXR or FITS instead");
  detail::check_dn_integers(path, image, meta.adc_bits);
  const int w = image.width(), h = image.height();
  if (w <= 0 || h <= 0) detail::fail(path, "cannot write: an empty image");
  const int bytes = meta.adc_bits <= 8 ? 1 : 2;
  const std::size_t row = 1 + std::size_t(w) * std::size_t(bytes);

  std::vector<unsigned char> o = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<unsigned char> ihdr;
  put32(ihdr, std::uint32_t(w));
  put32(ihdr, std::uint32_t(h));
  ihdr.insert(ihdr.end(), {static_cast<unsigned char>(8 * bytes), 0, 0, 0, 0});  // grey, deflate, adaptive, no interlace
  chunk(o, "IHDR", ihdr.data(), ihdr.size());
  for (const auto& [k, v] : detail::meta_to_attributes(meta)) text_chunk(path, o, k, v);

  // Filtered rows (filter byte 0, big-endian samples), compressed in blocks.
  constexpr int kRows = 64;
  const int blocks = (h + kRows - 1) / kRows;
  std::vector<std::vector<unsigned char>> packed(static_cast<std::size_t>(blocks));
  std::vector<uLong> adler(static_cast<std::size_t>(blocks));
  std::vector<std::size_t> length(static_cast<std::size_t>(blocks));
  starsim::parallel_for(0, blocks, [&](int b) {
    const int y0 = b * kRows, y1 = std::min(h, y0 + kRows);
    std::vector<unsigned char> raw(row * std::size_t(y1 - y0));
    unsigned char* q = raw.data();
    for (int y = y0; y < y1; ++y) {
      const float* src = image.row(y);
      *q++ = 0;
      if (bytes == 1) {
        for (int x = 0; x < w; ++x) *q++ = static_cast<unsigned char>(src[x]);
      } else {
        for (int x = 0; x < w; ++x) {
          const auto v = static_cast<std::uint16_t>(src[x]);
          *q++ = static_cast<unsigned char>(v >> 8);
          *q++ = static_cast<unsigned char>(v & 0xff);
        }
      }
    }
    adler[std::size_t(b)] = adler32(adler32(0L, Z_NULL, 0), raw.data(), uInt(raw.size()));
    length[std::size_t(b)] = raw.size();
    packed[std::size_t(b)] = deflate_block(raw.data(), raw.size(), b == blocks - 1);
  });
  std::vector<unsigned char> idat = {0x78, 0x01};  // zlib header: deflate, 32 KiB window, fastest
  uLong a = adler[0];
  for (int b = 0; b < blocks; ++b) {
    idat.insert(idat.end(), packed[std::size_t(b)].begin(), packed[std::size_t(b)].end());
    if (b > 0) a = adler32_combine(a, adler[std::size_t(b)], z_off_t(length[std::size_t(b)]));
  }
  put32(idat, std::uint32_t(a));
  chunk(o, "IDAT", idat.data(), idat.size());
  chunk(o, "IEND", nullptr, 0);
  write_bytes_atomic(path, o);
}

}  // namespace starsim::io
