// The detector chain (see detector.h for the model and the random-number
// layout). Rows run in parallel (TBB); each row is cut into segments of
// CounterBlocks::kMax pixels whose Philox blocks are computed together; the
// chain then runs over a segment in phases: batched fast paths (AVX-512 when
// the CPU has it, same bits as the scalar code) and the few flagged pixels
// one by one. Blooming, which couples the pixels of a column, splits the
// chain in three passes over the window.
#include "starsim/core/parallel.h"
#include "starsim/detector/detector.h"

#include <immintrin.h>
#include <tbb/blocked_range.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "starsim/core/error.h"
#include "starsim/detector/counter_batch.h"
#include "starsim/detector/sampling.h"

namespace starsim::detector {

// The flat-part table of the last mean used, shared by copies of a detector
// (the frames of one scene reuse it). A pure cache: the table is a function
// of the mean alone. Thread-safe.
struct FlatTableCache {
  std::mutex m;
  std::shared_ptr<const PoissonTable> table;
  std::shared_ptr<const PoissonTable> get(double mean) {
    std::lock_guard<std::mutex> lock(m);
    if (!table || table->mean() != mean) table = std::make_shared<const PoissonTable>(mean);
    return table;
  }
};

void DetectorParams::validate() const {
  sensor.validate();
  response.validate();
  dark.validate();
  noise.validate();
  full_well.validate();
  adc.validate();
}

namespace {

constexpr int kSeg = CounterBlocks::kMax;

enum class Out { Dn, Charge, Mean };

// Everything the per-pixel loop needs, resolved once per call.
struct Chain {
  const DetectorParams* p;
  const FixedPattern* fp;
  std::uint64_t seed;
  std::uint32_t frame;
  int full_width, ox, oy;
  double t, bgt, darkt;  // background * t, uniform dark rate * t
  double temp_factor;
  bool prnu, dark_map;
  double full_well, read, k, bias, max_dn;
  // Flat part of every pixel's mean (background + dark floor), drawn by table.
  double m0;
  std::shared_ptr<const PoissonTable> flat;  // null: no flat part
};

struct SegmentState {
  StandardNormal normal;
  CounterBlocks noise;
  float gain[kSeg], dark[kSeg];
  alignas(64) double mean[kSeg], ne[kSeg], z[kSeg], r[kSeg];
};

// Fixed-pattern rows for one segment: from `fp` when given, else computed.
void pattern_rows(const Chain& c, SegmentState& s, std::uint64_t item0, int X0, int Y, int n,
                  const double* in, const float*& g, const float*& d) {
  g = nullptr;
  d = nullptr;
  if (c.prnu) {
    if (c.fp) {
      g = c.fp->gain.row(Y - c.fp->gain.origin_y()) + (X0 - c.fp->gain.origin_x());
    } else if (c.bgt > 0.0 || std::any_of(in, in + n, [](double e) { return e != 0.0; })) {
      // Only segments with photo-electrons (star or background) need gains: 0 * gain = 0.
      c.p->response.prnu_gains(c.seed, item0, n, s.gain);
      g = s.gain;
    }
  }
  if (c.dark_map) {
    if (c.fp) {
      d = c.fp->dark_e_per_s.row(Y - c.fp->dark_e_per_s.origin_y()) + (X0 - c.fp->dark_e_per_s.origin_x());
    } else {
      c.p->dark.pixel_rates(c.seed, item0, n, s.dark);
      d = s.dark;
    }
  }
}

[[noreturn]] void bad_input(int x, int y, double v) {
  throw std::invalid_argument("Detector: expected_e at pixel (" + std::to_string(x) + ", " +
                              std::to_string(y) + ") is " + std::to_string(v) +
                              "; must be >= 0");
}

// The element-wise phases, cloned for x86-64-v4 (AVX-512) and chosen at load
// time; -ffp-contract=off keeps both clones' rounding identical.
#define STARSIM_CLONES __attribute__((target_clones("default", "arch=x86-64-v4")))

// Steps 1-2: mean_i = (e_i + background t) gain_i + rate_i t: PRNU multiplies
// all photo-electrons (star and sky light, EMVA 1288 measures it on flat
// illumination), not the dark signal.
STARSIM_CLONES void mean_phase(const double* in, const float* g, const float* d, double bgt, double t,
                               double darkt, int n, double* mean) {
  if (g && d)
    for (int i = 0; i < n; ++i) mean[i] = (in[i] + bgt) * double(g[i]) + double(d[i]) * t;
  else if (g)
    for (int i = 0; i < n; ++i) mean[i] = (in[i] + bgt) * double(g[i]) + darkt;
  else if (d)
    for (int i = 0; i < n; ++i) mean[i] = in[i] + bgt + double(d[i]) * t;
  else
    for (int i = 0; i < n; ++i) mean[i] = in[i] + (bgt + darkt);
}

// r_i = mean_i - m0; returns the mask of pixels with mean_i < m0.
__attribute__((target("avx512f"))) std::uint64_t residual_avx512(const double* mean, double m0, int n, double* r) {
  std::uint64_t below = 0;
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m512d v = _mm512_sub_pd(_mm512_loadu_pd(mean + i), _mm512_set1_pd(m0));
    _mm512_storeu_pd(r + i, v);
    below |= std::uint64_t(_mm512_cmp_pd_mask(v, _mm512_setzero_pd(), _CMP_LT_OQ)) << i;
  }
  for (; i < n; ++i) {
    r[i] = mean[i] - m0;
    below |= std::uint64_t(r[i] < 0.0) << i;
  }
  return below;
}

std::uint64_t residual_phase(const double* mean, double m0, int n, double* r) {
  static const bool avx512 = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0;
  }();
  if (avx512) return residual_avx512(mean, m0, n, r);
  std::uint64_t below = 0;
  for (int i = 0; i < n; ++i) {
    r[i] = mean[i] - m0;
    below |= std::uint64_t(r[i] < 0.0) << i;
  }
  return below;
}

// Steps 4-6: clip at full well, add read noise (z may be null), ADC.
STARSIM_CLONES void dn_phase(const double* ne, const double* z, double full_well, double read,
                             double bias, double k, double max_dn, int n, float* dn) {
  if (z)
    for (int i = 0; i < n; ++i) dn[i] = quantize_dn(bias + (std::min(ne[i], full_well) + read * z[i]) * k, max_dn);
  else
    for (int i = 0; i < n; ++i) dn[i] = quantize_dn(bias + std::min(ne[i], full_well) * k, max_dn);
}

// One segment of a row: n pixels starting at local (lx0, ly), in phases over
// the segment so that the common paths run in batches and only flagged pixels
// (slow paths, pixel-specific Poisson parts) are handled one by one.
//   Out::Dn     -> dn[i]            (fused chain, clip at full well)
//   Out::Charge -> q[i], z[i]       (electrons before full well, read-noise normal)
//   Out::Mean   -> q[i]             (mean electrons before full well)
template <bool kShot, bool kRead, Out kOut>
void segment(const Chain& c, SegmentState& s, int lx0, int ly, int n, const double* in, float* dn,
             double* q, double* z) {
  const int X0 = c.ox + lx0, Y = c.oy + ly;
  const std::uint64_t item0 = std::uint64_t(Y) * std::uint64_t(c.full_width) + std::uint64_t(X0);
  const float* g;
  const float* d;
  pattern_rows(c, s, item0, X0, Y, n, in, g, d);

  // Steps 1-2: mean electrons.
  double* mean = kOut == Out::Mean ? q : s.mean;
  bool bad = false;
  for (int i = 0; i < n; ++i) bad |= !(in[i] >= 0.0);
  if (bad)
    for (int i = 0; i < n; ++i)
      if (!(in[i] >= 0.0)) bad_input(X0 + i, Y, in[i]);
  mean_phase(in, g, d, c.bgt, c.t, c.darkt, n, mean);
  if constexpr (kOut == Out::Mean) return;

  if constexpr (kShot || kRead) counter_blocks(c.seed, Stream::Shot, c.frame, item0, n, s.noise);
  const std::uint32_t* w0 = s.noise.w[0];
  const std::uint32_t* w1 = s.noise.w[1];
  const std::uint32_t* w2 = s.noise.w[2];
  const std::uint32_t* w3 = s.noise.w[3];

  // Step 3: electrons. Poisson(m0) + Poisson(mean - m0) = Poisson(mean):
  // the flat part by table for all pixels, the rest by batched inversion
  // when small, one by one otherwise (PTRS, or the whole mean when mean < m0).
  double* ne = kOut == Out::Charge ? q : s.ne;
  if constexpr (kShot) {
    auto more = [&](int i) { return LazyCounterRng(c.seed, Stream::Shot, c.frame, item0 + std::uint64_t(i), 1); };
    const PoissonTable* flat = c.flat.get();
    const double* rest = mean;  // the part drawn from words 1, 2
    std::uint64_t below = 0;
    if (flat) {
      flat->batch(w0, n, ne);
      below = residual_phase(mean, c.m0, n, s.r);
      rest = s.r;
    } else {
      std::fill(ne, ne + n, 0.0);
    }
    for (std::uint64_t big = add_poisson_small(rest, w1, n, ne); big; big &= big - 1) {
      const int i = __builtin_ctzll(big);
      LazyCounterRng m = more(i);
      ne[i] += poisson(rest[i], w1[i], w2[i], m);
    }
    for (; below; below &= below - 1) {
      const int i = __builtin_ctzll(below);
      LazyCounterRng m = more(i);
      ne[i] = poisson(mean[i], w1[i], w2[i], m);
    }
  } else {
    std::copy(mean, mean + n, ne);
  }

  // Step 5's normals.
  double* zz = kOut == Out::Charge ? z : s.z;
  if constexpr (kRead) {
    for (std::uint64_t slow = s.normal.fast_batch(w3, n, zz); slow; slow &= slow - 1) {
      const int i = __builtin_ctzll(slow);
      LazyCounterRng more(c.seed, Stream::Read, c.frame, item0 + std::uint64_t(i));
      zz[i] = s.normal(w3[i], more);
    }
  }
  if constexpr (kOut == Out::Charge) return;

  // Steps 4-6: full well, read noise, ADC.
  dn_phase(ne, kRead ? zz : nullptr, c.full_well, c.read, c.bias, c.k, c.max_dn, n, dn);
}

// Windows up to this size run on the calling thread: task overhead would
// exceed the work (a 32 x 32 window takes ~5 us). Same results either way.
constexpr std::size_t kSerialPixels = 16384;

template <class Body>
void for_rows(int h, std::size_t pixels, const Body& body) {
  if (pixels <= kSerialPixels) {
    body(0, h);
    return;
  }
  starsim::parallel_for(tbb::blocked_range<int>(0, h),
                    [&](const tbb::blocked_range<int>& r) { body(r.begin(), r.end()); });
}

template <bool kShot, bool kRead, Out kOut>
void run_rows(const Chain& c, const ImageD& in, ImageF* dn, ImageD* q, ImageD* z) {
  const int w = in.width();
  for_rows(in.height(), in.size(), [&](int y0, int y1) {
    SegmentState s;
    for (int y = y0; y != y1; ++y) {
      for (int x = 0; x < w; x += kSeg) {
        const int n = std::min(kSeg, w - x);
        segment<kShot, kRead, kOut>(c, s, x, y, n, in.row(y) + x, dn ? dn->row(y) + x : nullptr,
                                    q ? q->row(y) + x : nullptr, z ? z->row(y) + x : nullptr);
      }
    }
  });
}

template <Out kOut>
void run_rows(bool shot, bool read, const Chain& c, const ImageD& in, ImageF* dn, ImageD* q, ImageD* z) {
  if (shot && read) run_rows<true, true, kOut>(c, in, dn, q, z);
  else if (shot) run_rows<true, false, kOut>(c, in, dn, q, z);
  else if (read) run_rows<false, true, kOut>(c, in, dn, q, z);
  else run_rows<false, false, kOut>(c, in, dn, q, z);
}

void bloom_image(ImageD& q, double full_well, bool integer_split) {
  const int w = q.width(), h = q.height();
  starsim::parallel_for(tbb::blocked_range<int>(0, w, 16), [&](const tbb::blocked_range<int>& r) {
    std::vector<int> work(2 * std::size_t(h + 2));
    for (int x = r.begin(); x != r.end(); ++x)
      bloom_column(q.data() + x, w, h, full_well, integer_split, work.data());
  });
}

}  // namespace

Detector::Detector(const DetectorParams& params)
    : p_(params), flat_cache_(std::make_shared<FlatTableCache>()) {
  p_.validate();
}

double Detector::saturation_dn() const {
  return std::min(p_.adc.max_dn(),
                  double(quantize_dn(p_.adc.bias_dn + p_.full_well.full_well_e * p_.adc.k_dn_per_e(),
                                     p_.adc.max_dn())));
}

namespace {

void check_window(const Detector& det, const Window& w) {
  if (det.frame().intersect(w) != w)
    throw std::invalid_argument("Detector: window (" + std::to_string(w.x0) + ", " +
                                std::to_string(w.y0) + ", " + std::to_string(w.width) + " x " +
                                std::to_string(w.height) + ") lies outside the sensor");
}

Chain make_chain(const Detector& det, const ImageD& in, double exposure_s, std::uint64_t seed,
                 std::uint32_t frame, const FixedPattern* fp,
                 FlatTableCache& cache) {
  require(std::isfinite(exposure_s) && exposure_s >= 0.0, "exposure_s", "must be finite and >= 0");
  check_window(det, in.window());
  const DetectorParams& p = det.params();
  Chain c{};
  c.p = &p;
  c.seed = seed;
  c.frame = frame;
  c.full_width = p.sensor.width_px;
  c.ox = in.origin_x();
  c.oy = in.origin_y();
  c.t = exposure_s;
  c.bgt = p.noise.background_e_per_px_s * c.t;
  c.temp_factor = p.dark.temperature_factor();
  c.darkt = p.dark.mean_rate_e_per_s() * c.t;
  c.prnu = p.response.prnu_rms > 0.0;
  c.dark_map = !p.dark.uniform();
  c.full_well = p.full_well.full_well_e;
  c.read = p.noise.read_noise_e;
  c.k = p.adc.k_dn_per_e();
  c.bias = p.adc.bias_dn;
  c.max_dn = p.adc.max_dn();
  if (fp && (c.prnu || c.dark_map)) {
    if (fp->seed != seed || fp->window.intersect(in.window()) != in.window() ||
        fp->gain.empty() == c.prnu || fp->dark_e_per_s.empty() == c.dark_map)
      throw std::invalid_argument(
          "Detector: fixed pattern does not match this detector, seed or window");
    c.fp = fp;
  }
  // The flat part: a pure function of the parameters and t, never of the
  // window. With DSNU it holds the dark floor max(0, dark - 3 dsnu), with
  // PRNU the background floor background * max(0, 1 - 3 prnu); the few pixels
  // below it (0.13 % per pattern) take the general sampler for their whole mean.
  const double floor_rate =
      c.dark_map ? c.temp_factor * std::max(0.0, p.dark.dark_current_e_per_s - 3.0 * p.dark.dsnu_e_per_s)
                 : p.dark.mean_rate_e_per_s();
  const double bg_floor = c.prnu ? std::max(0.0, 1.0 - 3.0 * p.response.prnu_rms) : 1.0;
  c.m0 = c.bgt * bg_floor + floor_rate * c.t;
  if (p.noise.shot_noise && c.m0 > 0.0 && c.m0 <= kPoissonTableMax) c.flat = cache.get(c.m0);
  return c;
}

}  // namespace

FixedPattern Detector::fixed_pattern(std::uint64_t seed, const Window& window) const {
  check_window(*this, window);
  FixedPattern fp;
  fp.seed = seed;
  fp.window = window;
  const bool prnu = p_.response.prnu_rms > 0.0, dark_map = !p_.dark.uniform();
  if (prnu) fp.gain = ImageF(window, 1.0f);
  if (dark_map) fp.dark_e_per_s = ImageF(window, 0.0f);
  if (!prnu && !dark_map) return fp;
  starsim::parallel_for(tbb::blocked_range<int>(0, window.height), [&](const tbb::blocked_range<int>& r) {
    for (int y = r.begin(); y != r.end(); ++y) {
      for (int x = 0; x < window.width; x += kSeg) {
        const int n = std::min(kSeg, window.width - x);
        const std::uint64_t item0 = p_.sensor.pixel_index(window.x0 + x, window.y0 + y);
        if (prnu) p_.response.prnu_gains(seed, item0, n, fp.gain.row(y) + x);
        if (dark_map) p_.dark.pixel_rates(seed, item0, n, fp.dark_e_per_s.row(y) + x);
      }
    }
  });
  return fp;
}

ImageD Detector::mean_electrons(const ImageD& expected_e, double exposure_s, std::uint64_t seed,
                                const FixedPattern* patterns) const {
  const Chain c = make_chain(*this, expected_e, exposure_s, seed, 0, patterns, *flat_cache_);
  ImageD q(expected_e.window());
  run_rows<Out::Mean>(false, false, c, expected_e, nullptr, &q, nullptr);
  if (p_.full_well.blooming && std::isfinite(c.full_well)) {
    bloom_image(q, c.full_well, false);
  } else {
    for (double& v : q.pixels()) v = std::min(v, c.full_well);
  }
  return q;
}

ImageF Detector::to_dn(const ImageD& electrons) const {
  ImageF out(electrons.window());
  const double inf = std::numeric_limits<double>::infinity();
  for (int y = 0; y < electrons.height(); ++y)
    dn_phase(electrons.row(y), nullptr, inf, 0.0, p_.adc.bias_dn, p_.adc.k_dn_per_e(), p_.adc.max_dn(),
             electrons.width(), out.row(y));
  return out;
}

ImageF Detector::noise_free_dn(const ImageD& expected_e, double exposure_s, std::uint64_t seed,
                               const FixedPattern* patterns) const {
  return to_dn(mean_electrons(expected_e, exposure_s, seed, patterns));
}

ImageF Detector::expose(const ImageD& expected_e, double exposure_s, std::uint64_t seed,
                        std::uint32_t frame, const FixedPattern* patterns) const {
  const Chain c = make_chain(*this, expected_e, exposure_s, seed, frame, patterns, *flat_cache_);
  const bool shot = p_.noise.shot_noise, read = c.read > 0.0;
  ImageF dn(expected_e.window());
  if (!p_.full_well.blooming || !std::isfinite(c.full_well)) {
    run_rows<Out::Dn>(shot, read, c, expected_e, &dn, nullptr, nullptr);
    return dn;
  }
  // Blooming: electrons of the whole window first, then the columns, then
  // read noise and ADC with the normals drawn in the first pass.
  ImageD q(expected_e.window()), z;
  if (read) z = ImageD(expected_e.window());
  run_rows<Out::Charge>(shot, read, c, expected_e, nullptr, &q, read ? &z : nullptr);
  bloom_image(q, c.full_well, shot);
  for_rows(q.height(), q.size(), [&](int y0, int y1) {
    for (int y = y0; y != y1; ++y)
      dn_phase(q.row(y), read ? z.row(y) : nullptr, c.full_well, c.read, c.bias, c.k, c.max_dn,
               q.width(), dn.row(y));
  });
  return dn;
}

}  // namespace starsim::detector
