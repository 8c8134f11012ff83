#pragma once
// The pipe protocol between starsim (plugins.cpp) and its SVG renderer
// starsim-svg (svg_renderer.cpp), both built from this tree: the greeting
// names the protocol and the version, so a renderer of another build is passed over.
#include <cstdint>
#include <string>

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace starsim::io::svg_protocol {

inline constexpr const char* kServe = "--serve";
inline constexpr int kAbi = 2;
inline constexpr std::uint64_t kMaxSvgBytes = std::uint64_t(1) << 30;

inline std::string greeting() { return "starsim-svg " + std::to_string(kAbi) + " " STARSIM_VERSION "\n"; }

}  // namespace starsim::io::svg_protocol
