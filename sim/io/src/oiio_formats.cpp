// The OpenImageIO plugin (oiio_plugin.h): EXR and PNG encoders and the
// generic OpenImageIO reader. Built as libstarsim_oiio.so, loaded by io on
// first use.
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#include <algorithm>
#include <cstdint>
#include <set>
#include <stdexcept>

#include "common.h"
#include "starsim/core/error.h"
#include "starsim/io/exr.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/png.h"
#include "oiio_plugin.h"

namespace fs = std::filesystem;
namespace OIIO = OIIO_NAMESPACE;

namespace starsim::io {
namespace {

using detail::fail;

// Encodes the interleaved buffer as `format` ("openexr", "png") in memory
// (io then writes the bytes atomically with checked writes, so a full disk or
// a file-size limit cannot leave a truncated file behind).
std::vector<unsigned char> encode(const fs::path& target, const char* format, const OIIO::ImageSpec& spec,
                                  const void* data) {
  auto out = OIIO::ImageOutput::create(format);
  if (!out) fail(target, std::string("cannot write: OpenImageIO has no ") + format + " writer: " + OIIO::geterror());
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput mem(bytes);
  out->set_ioproxy(&mem);
  if (!out->open(target.string(), spec)) fail(target, "cannot write: " + out->geterror());
  const bool ok = out->write_image(spec.format, data);
  const std::string err = ok ? std::string() : out->geterror();
  if (!out->close() || !ok) fail(target, "cannot write: " + (ok ? out->geterror() : err));
  return bytes;
}

void add_attributes(OIIO::ImageSpec& spec, const FrameMeta& meta) {
  for (const auto& [k, v] : detail::meta_to_attributes(meta)) spec.attribute(k, v);
}

template <class T>
void read_native(OIIO::ImageInput& in, const fs::path& p, OIIO::TypeDesc type, int nch,
                 std::vector<float>& out) {
  const auto& s = in.spec();
  std::vector<T> buf(std::size_t(s.width) * std::size_t(s.height) * std::size_t(nch));
  bool ok = false;
  {
#if defined(__SANITIZE_ADDRESS__)
    // OIIO 2.4's PNG reader longjmps out of libpng on a truncated file and
    // leaks a small error string; that leak is not ours to report.
    __lsan::ScopedDisabler oiio_internal;
#endif
    ok = in.read_image(0, 0, 0, nch, type, buf.data());
  }
  if (!ok) fail(p, "cannot read: " + in.geterror());
  out.assign(buf.begin(), buf.end());
}

bool is_float_type(OIIO::TypeDesc t) {
  return t.basetype == OIIO::TypeDesc::HALF || t.basetype == OIIO::TypeDesc::FLOAT ||
         t.basetype == OIIO::TypeDesc::DOUBLE;
}

std::vector<unsigned char> encode_exr(const fs::path& path, const ImageF& image, const FrameMeta& meta,
                                      std::span<const Channel> extra) {
  std::set<std::string> names{kExrMainChannel};
  for (const auto& c : extra) {
    if (c.name.empty() || !names.insert(c.name).second)
      throw std::invalid_argument("write_exr: extra channel name '" + c.name + "' is empty or repeated");
    if (c.image.width() != image.width() || c.image.height() != image.height())
      throw std::invalid_argument("write_exr: channel '" + c.name + "' size differs from the image");
  }
  const int nch = 1 + int(extra.size());
  OIIO::ImageSpec spec(image.width(), image.height(), nch, OIIO::TypeDesc::FLOAT);
  spec.x = spec.full_x = image.origin_x();
  spec.y = spec.full_y = image.origin_y();
  spec.channelnames.assign(1, kExrMainChannel);
  for (const auto& c : extra) spec.channelnames.push_back(c.name);
  spec.alpha_channel = -1;
  // Lossless either way: PIZ (wavelet + Huffman) is the faster and smaller for one noisy DN
  // channel (2048^2: 0.06 s, 2.8 MB against zip's 0.13 s, 3.7 MB); zip for several channels
  // (the float electrons plane: 0.36 s against PIZ's 0.49 s).
  spec.attribute("compression", nch == 1 ? "piz" : "zip");
  add_attributes(spec, meta);
  // OIIO stamps EXR capDate with the current time unless DateTime is given:
  // the file's date (SOURCE_DATE_EPOCH or the caller's), or empty, never the clock.
  std::string date = detail::file_date(meta);
  for (char& c : date)
    if (c == '-') c = ':';
    else if (c == 'T') c = ' ';
  spec.attribute("DateTime", date);
  for (const auto& c : extra)
    if (!c.unit.empty()) spec.attribute("starsim:unit:" + c.name, c.unit);

  std::vector<float> buf(image.size() * std::size_t(nch));
  for (std::size_t i = 0; i < image.size(); ++i) {
    buf[i * nch] = image.data()[i];
    for (int c = 1; c < nch; ++c) buf[i * nch + c] = extra[std::size_t(c - 1)].image.data()[i];
  }
  return encode(path, "openexr", spec, buf.data());
}

// expect: OIIO format name the file must have ("openexr", "png"), or nullptr.
FrameFile read_oiio(const fs::path& path, const char* expect, const char* what) {
  detail::require_readable_file(path);
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // raw sample values, never premultiplied
  auto in = OIIO::ImageInput::open(path.string(), &config);
  if (!in) fail(path, "cannot read: " + OIIO::geterror());
  if (expect && std::string(in->format_name()) != expect)
    fail(path, std::string("cannot read: not ") + what + " file (it is " + in->format_name() + ")");
  const OIIO::ImageSpec spec = in->spec();
  const int nch = spec.nchannels;
  if (spec.depth > 1) fail(path, "cannot read: a volume image (depth " + std::to_string(spec.depth) + ")");
  if (spec.width <= 0 || spec.height <= 0 || nch <= 0) fail(path, "cannot read: empty image");
  if (nch > 64) fail(path, "cannot read: " + std::to_string(nch) + " channels (at most 64)");
  detail::check_image_size(path, spec.width, spec.height, 8.0 * nch + 4.0);

  // Which channel is the frame.
  int main_ch = -1;
  for (int c = 0; c < nch; ++c)
    if (spec.channel_name(c) == kExrMainChannel) main_ch = c;
  if (main_ch < 0 && (nch == 1 || (nch == 2 && spec.alpha_channel == 1))) main_ch = 0;
  if (main_ch < 0) {
    std::string names;
    for (int c = 0; c < nch; ++c) {
      if (c) names += ',';
      names += spec.channel_name(c);
    }
    fail(path, "cannot read: " + std::to_string(nch) + " channels (" + names +
                   "); a mono frame (channel 'Y' or a single channel) is needed");
  }

  // Integer samples are read in their own type so they keep their raw values.
  OIIO::TypeDesc type = OIIO::TypeDesc::FLOAT;
  bool any_int = false, all_int = true;
  for (int c = 0; c < nch; ++c) {
    const bool f = is_float_type(spec.channelformat(c));
    any_int |= !f;
    all_int &= !f;
  }
  if (any_int && !all_int) fail(path, "cannot read: mixed integer and float channels");
  std::vector<float> buf;
  if (any_int) {
    type = spec.channelformat(0);
    for (int c = 1; c < nch; ++c)
      if (spec.channelformat(c) != type) fail(path, "cannot read: channels of different integer types");
    switch (type.basetype) {
      case OIIO::TypeDesc::UINT8: read_native<std::uint8_t>(*in, path, type, nch, buf); break;
      case OIIO::TypeDesc::INT8: read_native<std::int8_t>(*in, path, type, nch, buf); break;
      case OIIO::TypeDesc::UINT16: read_native<std::uint16_t>(*in, path, type, nch, buf); break;
      case OIIO::TypeDesc::INT16: read_native<std::int16_t>(*in, path, type, nch, buf); break;
      case OIIO::TypeDesc::UINT32: read_native<std::uint32_t>(*in, path, type, nch, buf); break;
      case OIIO::TypeDesc::INT32: read_native<std::int32_t>(*in, path, type, nch, buf); break;
      default: fail(path, std::string("cannot read: unsupported sample type ") + type.c_str());
    }
  } else {
    read_native<float>(*in, path, type, nch, buf);
  }
  in->close();

  FrameFile f;
  const std::size_t n = std::size_t(spec.width) * std::size_t(spec.height);
  auto plane = [&](int c) {
    ImageF img(spec.width, spec.height, 0.0f, spec.x, spec.y);
    for (std::size_t i = 0; i < n; ++i) img.data()[i] = buf[i * std::size_t(nch) + std::size_t(c)];
    return img;
  };
  f.image = plane(main_ch);
  for (const auto& a : spec.extra_attribs) f.attributes[a.name().string()] = a.get_string(0);
  for (int c = 0; c < nch; ++c) {
    if (c == main_ch || c == spec.alpha_channel) continue;
    const std::string name = spec.channel_name(c);
    const auto u = f.attributes.find("starsim:unit:" + name);
    f.channels.push_back({name, plane(c), u == f.attributes.end() ? std::string() : u->second});
  }
  f.meta = detail::meta_from_attributes(path, f.attributes);
  if (!f.meta.exposure_s) {
    const auto e = f.attributes.find("ExposureTime");
    double t = 0;
    if (e != f.attributes.end() && detail::parse_double(e->second, t)) f.meta.exposure_s = t;
  }
  return f;
}

}  // namespace
}  // namespace starsim::io

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

extern "C" __attribute__((visibility("default"))) const starsim::io::oiio_plugin::Api* starsim_oiio_plugin_api() {
  static const starsim::io::oiio_plugin::Api api{starsim::io::oiio_plugin::kAbi, STARSIM_VERSION,
                                                 &starsim::io::encode_exr,
                                                 &starsim::io::read_oiio};
  return &api;
}
