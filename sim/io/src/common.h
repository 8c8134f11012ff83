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

[[noreturn]] void fail(const std::filesystem::path& p, const std::string& reason);

// Shortest text that parses back to exactly the same double (std::to_chars).
std::string format_double(double v);
// Whole-string number parse (leading '+' and surrounding blanks allowed); false if not a number.
bool parse_double(std::string_view s, double& out);
bool parse_int64(std::string_view s, long long& out);
bool parse_uint64(std::string_view s, unsigned long long& out);

// Current UTC time as "YYYY-MM-DDThh:mm:ss".
std::string now_utc();
// meta.date_utc, or now_utc() if empty.
std::string date_or_now(const FrameMeta& meta);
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
// Throws InputError "p: cannot read: file does not exist" (or "is a folder").
void require_readable_file(const std::filesystem::path& p);

}  // namespace starsim::io::detail
