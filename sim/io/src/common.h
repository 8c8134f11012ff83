#pragma once
// Helpers shared by the format writers/readers (not installed).
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "starsim/core/image.h"
#include "starsim/io/frame.h"

namespace starsim::io::detail {

// InputError "p: reason" (one line; p as shown_path(p)).
[[noreturn]] void fail(const std::filesystem::path& p, const std::string& reason);

// InputError "path: cannot read: not a valid PNG file: why" unless the PNG's
// structure (chunks, CRCs, zlib stream, row filters) is sound (png_check.cpp).
void check_png_structure(const std::filesystem::path& path);

// Messages name a run's files by the path they will have (out/raw.csv), not
// by the hidden staging folder they are written in: show_as(staging, target)
// registers a staging folder (an empty target removes it); shown_path(p)
// rewrites a path inside a registered staging folder. Thread-safe.
void show_as(const std::filesystem::path& staging, const std::filesystem::path& target) noexcept;
std::filesystem::path shown_path(const std::filesystem::path& p);

// Shortest text that parses back to exactly the same double (std::to_chars).
std::string format_double(double v);
// Whole-string number parse (leading '+' and surrounding blanks allowed); false if not a number.
bool parse_double(std::string_view s, double& out);
bool parse_int64(std::string_view s, long long& out);
bool parse_uint64(std::string_view s, unsigned long long& out);

// SOURCE_DATE_EPOCH (reproducible-builds.org) as "YYYY-MM-DDThh:mm:ss" UTC,
// or "" when it is not set: files never carry the wall-clock time.
std::string source_date_utc();
// The date a file records: meta.date_utc, else source_date_utc() ("" = none).
std::string file_date(const FrameMeta& meta);
// "starsim 0.1.0"
std::string creator();

// Throws InputError unless 0 <= adc_bits <= 16.
void check_adc_bits(const std::filesystem::path& p, int adc_bits);
// Throws InputError unless every pixel is an integer in [0, 2^adc_bits - 1].
void check_dn_integers(const std::filesystem::path& p, const ImageF& img, int adc_bits);

// FrameMeta as "starsim:*" string attributes (EXR attributes, PNG text chunks).
std::vector<std::pair<std::string, std::string>> meta_to_attributes(const FrameMeta& meta);
// Inverse of meta_to_attributes; unknown attributes are ignored.
FrameMeta meta_from_attributes(const std::filesystem::path& p,
                               const std::map<std::string, std::string>& attrs);

// Lower-case extension including the dot (".fits").
std::string lower_extension(const std::filesystem::path& p);
// Throws InputError "p: cannot read frame: file does not exist" (or "it is a
// folder", "it is a FIFO ...": a FIFO or device is never opened, so it cannot
// block); starsim::require_regular_file (core/limits.h).
void require_readable_file(const std::filesystem::path& p);
// Throws InputError unless a width x height image (1..65536 px per side)
// needing bytes_per_pixel fits in this process's memory (core/limits.h).
void check_image_size(const std::filesystem::path& p, long long width, long long height, double bytes_per_pixel);

}  // namespace starsim::io::detail
