// FITS frames through CFITSIO. Layout and keywords: see fits.h.
#include "starsim/core/parallel.h"
#include "starsim/io/fits.h"

#include <fitsio.h>

#include <cctype>
#include <cmath>
#include <set>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "common.h"
#include "starsim/io/output_dir.h"

namespace fs = std::filesystem;

namespace starsim::io {
namespace {

using detail::fail;

constexpr std::size_t kHistoryText = 72;  // text columns 9..80 of a HISTORY card
constexpr const char* kScn = "SCN ";      // first card of a scenario line
constexpr const char* kScnMore = "SCN+";  // continuation card

// CFITSIO status -> one-line reason (clears CFITSIO's message stack).
std::string fits_reason(int status) {
  char text[FLEN_STATUS] = {};
  fits_get_errstatus(status, text);
  std::string first;
  char msg[FLEN_ERRMSG];
  while (fits_read_errmsg(msg)) {  // oldest first; keep the first detailed one
    if (first.empty()) first = msg;
  }
  std::string r = "CFITSIO error " + std::to_string(status) + ": " + text;
  if (!first.empty() && first != text) r += " (" + first + ")";
  for (auto& c : r)
    if (c == '\n') c = ' ';
  return r;
}

// Bytes outside printable ASCII and '%' as %XX.
std::string percent_encode(std::string_view s) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : s) {
    if (c < 32 || c > 126 || c == '%') {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += char(c);
    }
  }
  return out;
}

std::string percent_decode(std::string_view s) {
  auto val = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
  };
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && val(s[i + 1]) >= 0 && val(s[i + 2]) >= 0) {
      out += char(val(s[i + 1]) * 16 + val(s[i + 2]));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

// A numeric card with the shortest exact decimal form of v.
void write_number(fitsfile* f, const char* key, double v, const char* comment, int* status) {
  std::string val = detail::format_double(v);
  for (auto& c : val) c = char(std::toupper(static_cast<unsigned char>(c)));  // FITS exponent is 'E'
  if (val.find_first_of(".EN") == std::string::npos) val += ".0";              // keep it a real number
  char card[FLEN_CARD];
  std::snprintf(card, sizeof card, "%-8.8s= %20s / %s", key, val.c_str(), comment);
  fits_write_record(f, card, status);
}

void write_string(fitsfile* f, const char* key, const std::string& v, const char* comment, int* status) {
  if (v.size() <= 68) fits_write_key(f, TSTRING, key, const_cast<char*>(v.c_str()), comment, status);
  else fits_write_key_longstr(f, key, v.c_str(), comment, status);
}

// Closes a CFITSIO file if an exception leaves early (and clears its message stack).
struct FitsCloser {
  fitsfile*& f;
  ~FitsCloser() {
    int s = 0;
    if (f) fits_close_file(f, &s);
    fits_clear_errmsg();
  }
};

// Standard keywords as given: integer, real (shortest exact decimal) or string cards.
void write_keywords(fitsfile* f, const std::vector<FitsKeyword>& keywords, int* status) {
  for (const auto& k : keywords) {
    if (k.text.empty() && k.integer) {
      long long v = static_cast<long long>(k.number);
      fits_write_key(f, TLONGLONG, k.key.c_str(), &v, k.comment.c_str(), status);
    } else if (k.text.empty()) {
      write_number(f, k.key.c_str(), k.number, k.comment.c_str(), status);
    } else {
      write_string(f, k.key.c_str(), k.text, k.comment.c_str(), status);
    }
  }
}

// The card "HIERARCH STARSIM key = 'value'"; InputError if it cannot be one card.
std::string extra_card(const fs::path& p, const std::string& key, const std::string& value) {
  for (unsigned char c : key)
    if (!(std::isalnum(c) || c == '_' || c == '-' || c == '.'))
      fail(p, "extra key '" + key + "': FITS allows only letters, digits, '_', '-', '.'");
  std::string v;
  for (char c : percent_encode(value)) {
    v += c;
    if (c == '\'') v += '\'';
  }
  const std::string card = "HIERARCH STARSIM " + key + " = '" + v + "'";
  if (card.size() > 80)
    fail(p, "extra '" + key + "': key and value too long for one FITS card (" + std::to_string(card.size()) +
                " > 80 characters)");
  return card;
}

// The text of a FITS string value starting at the first quote ('' is a quote).
std::string quoted_value(std::string_view v) {
  const std::size_t q = v.find('\'');
  std::string out;
  if (q == std::string_view::npos) return out;
  for (std::size_t i = q + 1; i < v.size(); ++i) {
    if (v[i] == '\'') {
      if (i + 1 < v.size() && v[i + 1] == '\'') {
        out += '\'';
        ++i;
        continue;
      }
      break;
    }
    out += v[i];
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::string unquote(const std::string& v) {
  if (v.size() < 2 || v.front() != '\'') return v;
  std::string out;
  for (std::size_t i = 1; i + 1 < v.size(); ++i) {
    out += v[i];
    if (v[i] == '\'' && v[i + 1] == '\'') ++i;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

}  // namespace

std::vector<std::string> encode_scenario_cards(const std::string& scenario) {
  std::vector<std::string> cards;
  if (scenario.empty()) return cards;
  const std::size_t payload = kHistoryText - 4 - 2;  // room to turn a final ' ' into "%20"
  std::size_t start = 0;
  while (true) {
    const std::size_t nl = scenario.find('\n', start);
    const std::string enc = percent_encode(scenario.substr(start, nl == std::string::npos ? nl : nl - start));
    std::size_t i = 0;
    bool first = true;
    do {
      std::size_t len = std::min(payload, enc.size() - i);
      // Never cut a %XX escape.
      if (i + len < enc.size()) {
        if (len >= 1 && enc[i + len - 1] == '%') len -= 1;
        else if (len >= 2 && enc[i + len - 2] == '%') len -= 2;
      }
      std::string piece = enc.substr(i, len);
      if (!piece.empty() && piece.back() == ' ') piece.replace(piece.size() - 1, 1, "%20");
      cards.push_back((first ? kScn : kScnMore) + piece);
      first = false;
      i += len;
    } while (i < enc.size());
    if (nl == std::string::npos) break;
    start = nl + 1;
  }
  return cards;
}

std::string decode_scenario_cards(const std::vector<std::string>& cards) {
  std::string out;
  bool any = false;
  for (const auto& c : cards) {
    const bool more = c.rfind(kScnMore, 0) == 0;
    const bool line = c == "SCN" || c.rfind(kScn, 0) == 0;
    if (!more && !line) continue;
    if (line && any) out += '\n';
    out += percent_decode(c.size() > 4 ? std::string_view(c).substr(4) : std::string_view());
    any = true;
  }
  return out;
}

namespace {

// A standard keyword card; InputError when the key is not a plain FITS keyword or one write_fits sets itself.
// `table`: for a binary table's header (write_fits_table), whose reserved keys differ.
void check_keyword(const fs::path& p, const FitsKeyword& k, bool table = false) {
  static const std::set<std::string> own{"SIMPLE", "BITPIX", "NAXIS", "NAXIS1", "NAXIS2", "NAXIS3", "EXTEND",
                                         "BZERO", "BSCALE", "EXPTIME", "GAIN", "RDNOISE", "SATURATE", "BUNIT",
                                         "ADCBITS", "SEED", "FRAME", "XORIGIN", "YORIGIN", "DATE", "CREATOR",
                                         "PIXCONV", "END", "HISTORY", "COMMENT"};
  static const std::set<std::string> own_table{"SIMPLE",  "BITPIX",  "NAXIS",  "NAXIS1",  "NAXIS2",
                                               "EXTEND",  "XTENSION", "PCOUNT", "GCOUNT",  "TFIELDS",
                                               "EXTNAME", "CREATOR", "PIXCONV", "END",    "HISTORY", "COMMENT"};
  const bool reserved = table ? own_table.count(k.key) > 0 || k.key.rfind("TTYPE", 0) == 0 ||
                                    k.key.rfind("TFORM", 0) == 0 || k.key.rfind("TUNIT", 0) == 0
                              : own.count(k.key) > 0;
  bool ok = !k.key.empty() && k.key.size() <= 8;
  for (unsigned char c : k.key) ok = ok && ((c >= 'A' && c <= 'Z') || std::isdigit(c) || c == '-' || c == '_');
  if (!ok) fail(p, "keyword '" + k.key + "': FITS keywords are 1-8 characters A-Z, 0-9, '-', '_'");
  if (reserved) fail(p, "keyword '" + k.key + "' is written by starsim itself");
  if (k.text.empty() && !std::isfinite(k.number)) fail(p, "keyword '" + k.key + "': not a finite number");
  if (k.text.empty() && k.integer && (k.number != std::floor(k.number) || std::fabs(k.number) >= 9007199254740992.0))
    fail(p, "keyword '" + k.key + "': not an integer");
}

void write_fits_impl(const fs::path& path, const std::vector<const ImageF*>& planes, const FrameMeta& meta) {
  const ImageF& image = *planes.front();
  detail::check_adc_bits(path, meta.adc_bits);
  if (meta.adc_bits > 0) detail::check_dn_integers(path, image, meta.adc_bits);
  for (const auto& k : meta.keywords) check_keyword(path, k);
  const std::size_t n = image.size();
  const std::string date = detail::file_date(meta);

  for (const auto& [k, v] : meta.extras) extra_card(path, k, v);  // refuse bad extras before writing

  // Built in memory, then written with checked writes (write_bytes_atomic).
  // Sized for the whole file up front (the header with the scenario's HISTORY
  // cards, then the data), so that CFITSIO never grows and copies it.
  const std::size_t sample = meta.adc_bits == 0 ? 4 : meta.adc_bits <= 8 ? 1 : 2;
  const std::size_t guess = 2880 * (8 + (2 * meta.scenario.size() + 80 * meta.keywords.size()) / 2880) +
                            n * planes.size() * sample + 2880;
  struct Buffer {
    std::size_t size;
    void* p;
    explicit Buffer(std::size_t s) : size(s), p(std::malloc(s)) {}
    ~Buffer() { std::free(p); }
  } mem(guess);
  if (!mem.p) throw std::bad_alloc();
  LONGLONG data_end = 0, data_start = -1;
  {
    fitsfile* f = nullptr;
    int status = 0;
    if (fits_create_memfile(&f, &mem.p, &mem.size, 1 << 20, std::realloc, &status))
      fail(path, "cannot write: " + fits_reason(status));
    FitsCloser closer{f};
    long naxes[3] = {image.width(), image.height(), long(planes.size())};
    // FITS stores NAXIS1 (x) fastest, rows from the first: exactly Image's row-major layout.
    // The header first, complete, then the data: CFITSIO then never moves the
    // data unit to make room for more header blocks.
    if (meta.adc_bits == 0) fits_create_img(f, FLOAT_IMG, planes.size() > 1 ? 3 : 2, naxes, &status);
    else if (meta.adc_bits <= 8) fits_create_img(f, BYTE_IMG, 2, naxes, &status);
    else fits_create_img(f, USHORT_IMG, 2, naxes, &status);  // BITPIX 16, BZERO 32768
    if (meta.exposure_s) write_number(f, "EXPTIME", *meta.exposure_s, "[s] exposure time", &status);
    if (meta.gain_e_per_dn) write_number(f, "GAIN", *meta.gain_e_per_dn, "[e-/ADU] conversion gain", &status);
    if (meta.read_noise_e) write_number(f, "RDNOISE", *meta.read_noise_e, "[e-] read noise", &status);
    if (meta.saturate_dn) write_number(f, "SATURATE", *meta.saturate_dn, "[ADU] saturation level", &status);
    write_string(f, "BUNIT", meta.bunit, "unit of the pixel values", &status);
    int bits = meta.adc_bits;
    fits_write_key(f, TINT, "ADCBITS", &bits, "ADC resolution [bit]; 0 = float data", &status);
    if (meta.seed) {
      unsigned long long s = *meta.seed;
      fits_write_key(f, TULONGLONG, "SEED", &s, "simulation seed", &status);
    }
    if (meta.frame) {
      long long fr = *meta.frame;
      fits_write_key(f, TLONGLONG, "FRAME", &fr, "frame index in the run", &status);
    }
    if (image.origin_x() != 0 || image.origin_y() != 0) {
      int ox = image.origin_x(), oy = image.origin_y();
      fits_write_key(f, TINT, "XORIGIN", &ox, "0-based full-frame column of pixel (0,0)", &status);
      fits_write_key(f, TINT, "YORIGIN", &oy, "0-based full-frame row of pixel (0,0)", &status);
    }
    if (!date.empty()) write_string(f, "DATE", date, "UTC date (SOURCE_DATE_EPOCH or the caller's)", &status);
    write_string(f, "CREATOR", detail::creator(), "program that wrote this file", &status);
    write_string(f, "PIXCONV", kPixelConvention, "pixel convention", &status);
    fits_write_comment(f, "Image row y=0 is the first FITS row: FITS pixel (x+1, y+1) = image(x, y).", &status);
    for (const auto& [k, v] : meta.extras) fits_write_record(f, extra_card(path, k, v).c_str(), &status);
    write_keywords(f, meta.keywords, &status);
    const auto cards = encode_scenario_cards(meta.scenario);
    if (!cards.empty()) {
      fits_write_comment(f, "Scenario TOML follows as HISTORY cards: 'SCN ' starts a line, 'SCN+'", &status);
      fits_write_comment(f, "continues it; %XX is the byte XX (hex).", &status);
      for (const auto& c : cards) fits_write_history(f, c.c_str(), &status);
    }
    // The data: CFITSIO writes the last sample, which sizes the data unit;
    // the samples are then converted here, in parallel, into the buffer
    // (big-endian; 16 bit as v - 32768 for BZERO 32768).
    const std::size_t total = n * planes.size();
    {
      const ImageF& last_plane = *planes.back();
      float last = last_plane.data()[n - 1];
      if (meta.adc_bits == 0) {
        fits_write_img(f, TFLOAT, LONGLONG(total), 1, &last, &status);
      } else if (meta.adc_bits <= 8) {
        unsigned char b = static_cast<unsigned char>(last);
        fits_write_img(f, TBYTE, LONGLONG(total), 1, &b, &status);
      } else {
        unsigned short b = static_cast<unsigned short>(last);
        fits_write_img(f, TUSHORT, LONGLONG(total), 1, &b, &status);
      }
    }
    LONGLONG head = 0;
    fits_get_hduaddrll(f, &head, &data_start, &data_end, &status);
    if (status) fail(path, "cannot write: " + fits_reason(status));
    fitsfile* done = f;
    f = nullptr;
    if (fits_close_file(done, &status)) fail(path, "cannot write: " + fits_reason(status));
  }
  if (data_end <= 0 || std::size_t(data_end) > mem.size || data_start < 0 ||
      std::size_t(data_start) + n * planes.size() * sample > std::size_t(data_end))
    fail(path, "cannot write: CFITSIO produced no complete file");
  unsigned char* out = static_cast<unsigned char*>(mem.p) + data_start;
  const int rows = image.height(), width = image.width();
  starsim::parallel_for(0, int(planes.size()) * rows, [&](int r) {
    const float* src = planes[std::size_t(r / rows)]->row(r % rows);
    unsigned char* q = out + std::size_t(r) * std::size_t(width) * sample;
    for (int x = 0; x < width; ++x) {
      if (sample == 1) {
        q[x] = static_cast<unsigned char>(src[x]);
      } else if (sample == 2) {
        const auto v = static_cast<std::uint16_t>(static_cast<std::uint16_t>(src[x]) ^ 0x8000u);
        q[2 * x] = static_cast<unsigned char>(v >> 8);
        q[2 * x + 1] = static_cast<unsigned char>(v & 0xff);
      } else {
        std::uint32_t v;
        std::memcpy(&v, &src[x], 4);
        for (int k = 0; k < 4; ++k) q[4 * x + k] = static_cast<unsigned char>(v >> (24 - 8 * k));
      }
    }
  });
  write_bytes_atomic(path, {static_cast<const unsigned char*>(mem.p), std::size_t(data_end)});
}

}  // namespace

void write_fits_table(const fs::path& path, const Table& table, const std::vector<FitsKeyword>& keywords) {
  for (const auto& k : keywords) check_keyword(path, k, true);
  const auto& cols = table.columns();
  if (cols.empty()) fail(path, "cannot write a table without columns");
  std::vector<std::string> ttype, tform, tunit;
  std::vector<std::size_t> width(cols.size(), 1);
  for (std::size_t c = 0; c < cols.size(); ++c) {
    if (cols[c].type == ColumnType::Text)
      for (std::size_t r = 0; r < table.rows(); ++r) width[c] = std::max(width[c], table.text(r, c).size());
    ttype.push_back(cols[c].name);
    tform.push_back(cols[c].type == ColumnType::Text      ? std::to_string(width[c]) + "A"
                    : cols[c].type == ColumnType::Integer ? "K"
                                                          : "D");
    tunit.push_back(cols[c].unit);
  }
  auto ptrs = [](std::vector<std::string>& v) {
    std::vector<char*> p;
    for (auto& s : v) p.push_back(s.data());
    return p;
  };
  auto pt = ptrs(ttype), pf = ptrs(tform), pu = ptrs(tunit);
  struct Buffer {
    std::size_t size = 1 << 16;
    void* p = std::malloc(1 << 16);
    ~Buffer() { std::free(p); }
  } mem;
  if (!mem.p) throw std::bad_alloc();
  LONGLONG end = 0;
  {
    fitsfile* f = nullptr;
    int status = 0;
    if (fits_create_memfile(&f, &mem.p, &mem.size, 1 << 16, std::realloc, &status))
      fail(path, "cannot write: " + fits_reason(status));
    FitsCloser closer{f};
    fits_create_img(f, BYTE_IMG, 0, nullptr, &status);
    write_string(f, "CREATOR", detail::creator(), "program that wrote this file", &status);
    std::string name = table.name().empty() ? "TABLE" : table.name();
    fits_create_tbl(f, BINARY_TBL, LONGLONG(table.rows()), int(cols.size()), pt.data(), pf.data(), pu.data(),
                    name.data(), &status);
    write_string(f, "CREATOR", detail::creator(), "program that wrote this file", &status);
    write_string(f, "PIXCONV", kPixelConvention, "pixel convention of positions", &status);
    write_keywords(f, keywords, &status);
    const LONGLONG rows = LONGLONG(table.rows());
    for (std::size_t c = 0; c < cols.size() && rows > 0 && !status; ++c) {
      const int col = int(c) + 1;
      if (cols[c].type == ColumnType::Text) {
        std::vector<std::string> v(table.rows());
        std::vector<char*> p(table.rows());
        for (std::size_t r = 0; r < table.rows(); ++r) {
          v[r] = table.text(r, c);
          p[r] = v[r].data();
        }
        fits_write_col(f, TSTRING, col, 1, 1, rows, p.data(), &status);
      } else if (cols[c].type == ColumnType::Integer) {
        std::vector<LONGLONG> v(table.rows());
        for (std::size_t r = 0; r < table.rows(); ++r) v[r] = table.integer(r, c);
        fits_write_col(f, TLONGLONG, col, 1, 1, rows, v.data(), &status);
      } else {
        std::vector<double> v(table.rows());
        for (std::size_t r = 0; r < table.rows(); ++r) v[r] = table.real(r, c);
        // CFITSIO writes NaN bit patterns through unchanged for TDOUBLE.
        fits_write_col(f, TDOUBLE, col, 1, 1, rows, v.data(), &status);
      }
    }
    LONGLONG head = 0, start = 0;
    fits_get_hduaddrll(f, &head, &start, &end, &status);  // end: the padded end of the table
    if (status) fail(path, "cannot write: " + fits_reason(status));
    fitsfile* done = f;
    f = nullptr;
    if (fits_close_file(done, &status)) fail(path, "cannot write: " + fits_reason(status));
  }
  if (end <= 0 || std::size_t(end) > mem.size) fail(path, "cannot write: CFITSIO produced no complete file");
  write_bytes_atomic(path, {static_cast<const unsigned char*>(mem.p), std::size_t(end)});
}

void write_fits(const fs::path& path, const ImageF& image, const FrameMeta& meta) {
  write_fits_impl(path, {&image}, meta);
}

void write_fits_planes(const fs::path& path, const std::vector<ImageF>& planes, const FrameMeta& meta) {
  if (planes.empty()) fail(path, "no image plane to write");
  if (meta.adc_bits != 0) fail(path, "image planes are written as float data (adc_bits 0)");
  std::vector<const ImageF*> p;
  for (const ImageF& im : planes) {
    if (im.width() != planes[0].width() || im.height() != planes[0].height())
      fail(path, "image planes of different sizes");
    p.push_back(&im);
  }
  write_fits_impl(path, p, meta);
}

FrameFile read_fits(const fs::path& path) {
  detail::require_readable_file(path);
  fitsfile* f = nullptr;
  int status = 0;
  if (fits_open_diskfile(&f, path.c_str(), READONLY, &status)) fail(path, "cannot read: " + fits_reason(status));
  FitsCloser closer{f};
  auto check = [&](const char* what) {
    if (status) fail(path, std::string("cannot read ") + what + ": " + fits_reason(status));
  };

  // First image HDU holding data.
  int naxis = 0;
  while (true) {
    int type = 0;
    fits_get_hdu_type(f, &type, &status);
    check("header");
    if (type == IMAGE_HDU) {
      fits_get_img_dim(f, &naxis, &status);
      check("header");
      if (naxis > 0) break;
    }
    if (fits_movrel_hdu(f, 1, nullptr, &status) == END_OF_FILE) {
      status = 0;
      fits_clear_errmsg();
      fail(path, "cannot read: no image data in any HDU");
    }
    check("header");
  }
  long naxes[3] = {0, 0, 1};
  if (naxis > 3) fail(path, "cannot read: NAXIS = " + std::to_string(naxis) + "; a 2-D image is needed");
  fits_get_img_size(f, naxis, naxes, &status);
  check("header");
  if (naxis == 1 || naxes[2] != 1)
    fail(path, "cannot read: image of " + std::to_string(naxis) + " axes; a 2-D image is needed");

  detail::check_image_size(path, naxes[0], naxes[1], 8.0);
  FrameFile out;
  ImageF img(static_cast<int>(naxes[0]), static_cast<int>(naxes[1]));
  long fpixel[3] = {1, 1, 1};
  int anynul = 0;
  fits_read_pix(f, TFLOAT, fpixel, LONGLONG(img.size()), nullptr, img.data(), &anynul, &status);
  check("pixels");

  // Keywords.
  int nkeys = 0, more = 0;
  fits_get_hdrspace(f, &nkeys, &more, &status);
  check("header");
  std::vector<std::string> history;
  for (int i = 1; i <= nkeys; ++i) {
    char key[FLEN_KEYWORD], value[FLEN_VALUE], comment[FLEN_COMMENT], card[FLEN_CARD];
    fits_read_keyn(f, i, key, value, comment, &status);
    fits_read_record(f, i, card, &status);
    check("header");
    const std::string k = key;
    if (std::strncmp(card, "HIERARCH STARSIM ", 17) == 0) {
      const std::string_view rest(card + 17);
      const std::size_t eq = rest.find('=');
      std::string name(rest.substr(0, eq));
      while (!name.empty() && name.back() == ' ') name.pop_back();
      for (auto& c : name) c = char(std::tolower(static_cast<unsigned char>(c)));  // CFITSIO wrote it upper-case
      out.meta.extras[name] = percent_decode(quoted_value(eq == std::string_view::npos ? "" : rest.substr(eq + 1)));
      continue;
    }
    if (k == "HISTORY") {
      std::string t = std::strlen(card) > 8 ? std::string(card + 8) : std::string();
      while (!t.empty() && t.back() == ' ') t.pop_back();
      history.push_back(t);
      continue;
    }
    if (k.empty() || k == "COMMENT" || k == "CONTINUE") continue;
    std::string v = value;
    if (!v.empty() && v.front() == '\'') {
      char* longstr = nullptr;
      int s = 0;
      if (fits_read_key_longstr(f, key, &longstr, nullptr, &s) == 0 && longstr) {
        v = longstr;
      } else {
        v = unquote(v);
        fits_clear_errmsg();
      }
      if (longstr) fits_free_memory(longstr, &s);
    }
    out.attributes.emplace(k, v);
  }

  auto number = [&](const char* key) -> std::optional<double> {
    const auto it = out.attributes.find(key);
    if (it == out.attributes.end()) return std::nullopt;
    std::string s = it->second;
    for (auto& c : s)
      if (c == 'D' || c == 'd') c = 'E';  // FITS allows a D exponent
    double d = 0;
    if (!detail::parse_double(s, d)) fail(path, std::string("keyword ") + key + ": '" + it->second + "' is not a number");
    return d;
  };
  FrameMeta& m = out.meta;
  m.exposure_s = number("EXPTIME");
  if (!m.exposure_s) m.exposure_s = number("EXPOSURE");
  m.gain_e_per_dn = number("GAIN");
  m.read_noise_e = number("RDNOISE");
  m.saturate_dn = number("SATURATE");
  if (auto it = out.attributes.find("BUNIT"); it != out.attributes.end()) m.bunit = it->second;
  if (auto b = number("ADCBITS")) m.adc_bits = int(*b);
  if (auto it = out.attributes.find("SEED"); it != out.attributes.end()) {
    unsigned long long s = 0;
    if (!detail::parse_uint64(it->second, s)) fail(path, "keyword SEED: '" + it->second + "' is not an unsigned integer");
    m.seed = s;
  }
  if (auto it = out.attributes.find("FRAME"); it != out.attributes.end()) {
    long long fr = 0;
    if (!detail::parse_int64(it->second, fr)) fail(path, "keyword FRAME: '" + it->second + "' is not an integer");
    m.frame = fr;
  }
  if (auto it = out.attributes.find("DATE"); it != out.attributes.end()) m.date_utc = it->second;
  m.scenario = decode_scenario_cards(history);
  const int ox = int(number("XORIGIN").value_or(0)), oy = int(number("YORIGIN").value_or(0));
  img.set_origin(ox, oy);
  out.image = std::move(img);
  return out;
}

}  // namespace starsim::io
