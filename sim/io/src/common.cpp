#include "common.h"

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <map>
#include <mutex>

#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/core/parallel.h"

namespace fs = std::filesystem;

namespace starsim::io::detail {

namespace {
std::mutex g_shown_mutex;
std::map<fs::path, fs::path> g_shown;  // staging folder -> run folder
}  // namespace

void show_as(const fs::path& staging, const fs::path& target) noexcept {
  try {
    std::lock_guard<std::mutex> g(g_shown_mutex);
    if (target.empty()) g_shown.erase(staging);
    else g_shown[staging] = target;
  } catch (...) {
  }
}

fs::path shown_path(const fs::path& p) {
  std::lock_guard<std::mutex> g(g_shown_mutex);
  for (const auto& [staging, target] : g_shown) {
    auto [a, b] = std::mismatch(staging.begin(), staging.end(), p.begin(), p.end());
    if (a != staging.end()) continue;
    fs::path out = target;
    for (; b != p.end(); ++b) out /= *b;
    return out;
  }
  return p;
}

void fail(const fs::path& p, const std::string& reason) {
  std::string msg = shown_path(p).string() + ": " + reason;
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
  for (std::size_t i = 0; (i = msg.find('\n', i)) != std::string::npos;) msg.replace(i, 1, "; ");  // one line
  throw InputError(msg);
}

std::string format_double(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

namespace {
std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}
template <class T>
bool parse_whole(std::string_view s, T& out) {
  s = trim(s);
  const bool plus = !s.empty() && s.front() == '+';
  if (plus) s.remove_prefix(1);
  if (s.empty() || (plus && (s.front() == '-' || s.front() == '+'))) return false;  // "+-1.5" is not a number
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}
}  // namespace

bool parse_double(std::string_view s, double& out) { return parse_whole(s, out); }
bool parse_int64(std::string_view s, long long& out) { return parse_whole(s, out); }
bool parse_uint64(std::string_view s, unsigned long long& out) { return parse_whole(s, out); }

std::string source_date_utc() {
  const char* e = std::getenv("SOURCE_DATE_EPOCH");
  long long secs = 0;
  if (!e || !parse_int64(e, secs) || secs < 0 || secs > 253402300799LL) return {};  // up to 9999-12-31
  const std::time_t t = std::time_t(secs);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

std::string file_date(const FrameMeta& meta) { return meta.date_utc.empty() ? source_date_utc() : meta.date_utc; }

std::string creator() { return std::string("starsim ") + STARSIM_VERSION; }

void check_adc_bits(const fs::path& p, int adc_bits) {
  if (adc_bits < 0 || adc_bits > 16)
    fail(p, "adc_bits = " + std::to_string(adc_bits) + " is outside 0..16 (0 = float data)");
}

void check_dn_integers(const fs::path& p, const ImageF& img, int adc_bits) {
  const float max = float(std::ldexp(1.0, adc_bits) - 1.0);
  // Range first (NaN fails it), then integrality by an exact int conversion (max < 2^17).
  auto ok = [max](float v) { return v >= 0.0f && v <= max && float(static_cast<std::int32_t>(v)) == v; };
  std::atomic<bool> bad{false};
  starsim::parallel_for(0, img.height(), [&](int y) {
    const float* r = img.row(y);
    for (int x = 0; x < img.width(); ++x)
      if (!ok(r[x])) bad.store(true, std::memory_order_relaxed);
  });
  if (!bad) return;
  for (int y = 0; y < img.height(); ++y) {  // the first offending pixel, in row order
    const float* r = img.row(y);
    for (int x = 0; x < img.width(); ++x)
      if (!ok(r[x]))
        fail(p, "pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") = " + format_double(r[x]) +
                    " is not an integer DN in [0, " + format_double(max) + "] for adc_bits = " +
                    std::to_string(adc_bits));
  }
}

std::vector<std::pair<std::string, std::string>> meta_to_attributes(const FrameMeta& m) {
  std::vector<std::pair<std::string, std::string>> a;
  auto num = [&](const char* k, const std::optional<double>& v) {
    if (v) a.emplace_back(k, format_double(*v));
  };
  num("starsim:exposure_s", m.exposure_s);
  num("starsim:gain_e_per_dn", m.gain_e_per_dn);
  num("starsim:read_noise_e", m.read_noise_e);
  num("starsim:saturate_dn", m.saturate_dn);
  a.emplace_back("starsim:adc_bits", std::to_string(m.adc_bits));
  a.emplace_back("starsim:bunit", m.bunit);
  if (m.seed) a.emplace_back("starsim:seed", std::to_string(*m.seed));
  if (m.frame) a.emplace_back("starsim:frame", std::to_string(*m.frame));
  if (!m.scenario.empty()) a.emplace_back("starsim:scenario", m.scenario);
  if (const std::string d = file_date(m); !d.empty()) a.emplace_back("starsim:date", d);
  a.emplace_back("starsim:convention", kPixelConvention);
  a.emplace_back("starsim:creator", creator());
  for (const auto& [k, v] : m.extras) a.emplace_back("starsim:extra:" + k, v);
  return a;
}

FrameMeta meta_from_attributes(const fs::path& p, const std::map<std::string, std::string>& attrs) {
  FrameMeta m;
  auto bad = [&](const std::string& k, const std::string& v) {
    fail(p, "attribute '" + k + "': '" + v + "' is not a valid number");
  };
  for (const auto& [k, v] : attrs) {
    if (k.rfind("starsim:", 0) != 0) continue;
    const std::string key = k.substr(8);
    double d = 0;
    long long i = 0;
    unsigned long long u = 0;
    if (key == "exposure_s" || key == "gain_e_per_dn" || key == "read_noise_e" || key == "saturate_dn") {
      if (!parse_double(v, d)) bad(k, v);
      (key == "exposure_s" ? m.exposure_s : key == "gain_e_per_dn" ? m.gain_e_per_dn
       : key == "read_noise_e" ? m.read_noise_e : m.saturate_dn) = d;
    } else if (key == "adc_bits") {
      if (!parse_int64(v, i) || i < 0 || i > 16) bad(k, v);
      m.adc_bits = int(i);
    } else if (key == "bunit") {
      m.bunit = v;
    } else if (key == "seed") {
      if (!parse_uint64(v, u)) bad(k, v);
      m.seed = u;
    } else if (key == "frame") {
      if (!parse_int64(v, i)) bad(k, v);
      m.frame = i;
    } else if (key == "scenario") {
      m.scenario = v;
    } else if (key == "date") {
      m.date_utc = v;
    } else if (key.rfind("extra:", 0) == 0) {
      m.extras[key.substr(6)] = v;
    }
  }
  return m;
}

std::string lower_extension(const fs::path& p) {
  std::string e = p.extension().string();
  for (auto& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

void require_readable_file(const fs::path& p) { require_regular_file(p, "frame"); }

void check_image_size(const fs::path& p, long long width, long long height, double bytes_per_pixel) {
  if (width < 1 || height < 1 || width > 65536 || height > 65536)
    fail(p, "cannot read: image of " + std::to_string(width) + " x " + std::to_string(height) +
                " px; starsim reads frames of 1..65536 px per side");
  const std::string m = memory_excess(bytes_per_pixel * double(width) * double(height),
                                      "reading this " + std::to_string(width) + " x " + std::to_string(height) + " px image");
  if (!m.empty()) fail(p, "cannot read: " + m);
}

}  // namespace starsim::io::detail
