#pragma once
// Resource limits that apply to this process, checked before large work is
// started so that absurd input fails with a clear message instead of
// std::bad_alloc, an OOM kill or an endless loop.
//
// | function               | what it returns                                               |
// |------------------------|---------------------------------------------------------------|
// | memory_limit_bytes()   | what this process may still allocate: min(physical RAM,        |
// |                        | RLIMIT_AS / RLIMIT_DATA minus its virtual size, the cgroup's    |
// |                        | memory.max - memory.current (v2; v1 limit_in_bytes - usage))   |
// | read_text_file(...)    | a regular file's bytes, refusing non-regular files (FIFO,      |
// |                        | device, folder) and files over a cap without reading them      |
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

namespace starsim {

// Bytes this process may allocate at most (see the table above); 0 if unknown.
double memory_limit_bytes();

// "<what> needs about X GB, more than half of the Y GB this process may use
// (<which limit>)" when `bytes` exceeds `fraction` of the memory limit, else "".
std::string memory_excess(double bytes, const std::string& what, double fraction = 0.5);
// Throws InputError "<where>: " + memory_excess(...) if that is not empty.
// `where` is the message prefix (e.g. "s.toml:4: key 'camera.width_px'").
void check_memory(double bytes, const std::string& where, const std::string& what, double fraction = 0.5);

// Caps of read_text_file, by kind of input (stated in README "Input limits").
inline constexpr std::size_t kMaxScenarioBytes = 64u << 20;   // 64 MiB
inline constexpr std::size_t kMaxCsvBytes = 512u << 20;       // 512 MiB
inline constexpr std::size_t kMaxJsonBytes = 256u << 20;      // 256 MiB

// The whole content of `path`. InputError "path: cannot read <what>: reason"
// when the file is missing, is not a regular file (checked before it is
// opened, so a FIFO or /dev/zero never blocks or streams), or is larger
// than max_bytes.
std::string read_text_file(const std::filesystem::path& path, std::size_t max_bytes, std::string_view what);

// JSON documents deeper than this are refused before they are parsed: the
// JSON library copies and prints nested values recursively, so a few hundred
// KB of "[[[[..." would overflow the stack.
inline constexpr std::size_t kMaxJsonDepth = 64;
// InputError "<where>: JSON nested deeper than kMaxJsonDepth levels" if the
// text's arrays/objects (outside strings) nest deeper than kMaxJsonDepth.
void check_json_nesting(std::string_view text, const std::string& where);

// InputError unless `path` is an existing regular file (a frame, a table);
// does not open it.
void require_regular_file(const std::filesystem::path& path, std::string_view what);

}  // namespace starsim
