// Source extraction (extract.h): maps, filter, blobs, deblending, centroids.
#include "starsim/analysis/extract.h"

#include <tbb/blocked_range.h>

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <stdexcept>
#include <type_traits>

#include "starsim/core/error.h"
#include "starsim/core/parallel.h"

namespace starsim::analysis {

void ExtractParams::validate() const {
  background.validate();
  if (threshold_mode == ThresholdMode::Fixed)
    require(std::isfinite(threshold_dn) && threshold_dn > 0.0, "threshold_dn", "must be > 0 (DN above the local level)");
  else
    require(std::isfinite(k_sigma) && k_sigma > 0.0, "k_sigma", "must be > 0");
  require(std::isfinite(filter_fwhm_px) && filter_fwhm_px >= 0.0 && filter_fwhm_px <= 20.0, "filter_fwhm_px",
          "must be in [0, 20] px (0 = no filter)");
  require(min_area_px >= 1, "min_area_px", "must be >= 1");
  require(max_area_px >= 0, "max_area_px", "must be >= 0 (0 = no limit)");
  require(max_area_px == 0 || max_area_px >= min_area_px, "max_area_px", "must be >= min_area_px (or 0 = no limit)");
  deblend.validate();
  require(roi_margin_px >= 0 && roi_margin_px <= 64, "roi_margin_px", "must be in 0..64");
  require(std::isnan(gain_e_per_dn) || (std::isfinite(gain_e_per_dn) && gain_e_per_dn > 0.0), "gain_e_per_dn",
          "must be > 0 (or NaN = unknown)");
  require(!std::isnan(saturation_dn) && saturation_dn > 0.0, "saturation_dn", "must be > 0 DN (inf = none)");
  make_centroider(centroider);  // validates the method's own parameters
}

std::string describe_source_flags(std::uint32_t flags) {
  static const std::pair<std::uint32_t, const char*> names[] = {
      {kSourceSaturated, "saturated"},
      {kSourceFrameEdge, "frame edge"},
      {kSourceDeblended, "deblended"},
      {kSourceMaskedNeighbour, "neighbour masked"},
      {kSourceCentroidFailed, "centroid failed"}};
  std::string s;
  for (const auto& [bit, name] : names)
    if (flags & bit) s += (s.empty() ? "" : ", ") + std::string(name);
  return s.empty() ? "ok" : s;
}

namespace {

// The detection filter: a Gaussian of the given FWHM cut at 2 sigma, 1-D taps (sum 1).
std::vector<float> filter_taps(double fwhm) {
  if (fwhm <= 0) return {1.0f};
  const double s = fwhm / (2.0 * std::sqrt(2.0 * std::log(2.0)));
  const int r = std::max(1, int(std::ceil(2.0 * s)));
  std::vector<double> k(std::size_t(2 * r + 1));
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[std::size_t(i + r)] = std::exp(-0.5 * i * i / (s * s));
  std::vector<float> out;
  for (double v : k) out.push_back(float(v / sum));
  return out;
}

// The method's parameters for one source on a background-subtracted cutout.
CentroiderParams localise(const CentroiderParams& given, double threshold, const NoiseModel& noise) {
  return std::visit(
      [&](auto p) -> CentroiderParams {
        using P = std::decay_t<decltype(p)>;
        p.noise = noise;
        if constexpr (std::is_same_v<P, ThresholdCogParams> || std::is_same_v<P, SquaredCogParams>) {
          p.threshold_dn = threshold;
        } else if constexpr (std::is_same_v<P, CogParams>) {
          p.threshold_dn = threshold;
          p.background_dn = 0.0;
        } else if constexpr (std::is_same_v<P, WindowedCogParams>) {
          p.background_dn = 0.0;
        } else {
          p.fit_background = false;
          p.background_dn = 0.0;
        }
        return p;
      },
      given);
}

// A run of detected pixels on one row, [x0, x1], with per-pixel values from
// the detection pass (offset into the row's value arrays).
struct Run {
  int x0, x1;
  std::size_t first;
};
struct RowRuns {
  std::vector<Run> runs;
  std::vector<float> det, level, rms;  // per detected pixel of the row, in run order
};

struct Pix {  // a detected pixel (frame-relative) and its values
  int x, y;
  float f, v, det, level, rms;
};

struct Pending {  // a source before ordering
  std::vector<Pix> pixels;
  int blob = 0, blob_sources = 1;
};

}  // namespace

Extraction extract(const ImageF& img, const ExtractParams& p) {
  p.validate();
  if (img.empty()) throw std::invalid_argument("the image is empty");
  Extraction out;
  out.background = estimate_background_mesh(img, p.background);
  const BackgroundMap& bg = out.background;
  if (p.threshold_mode == ThresholdMode::Sigma && !(bg.global_rms > 0))
    throw std::invalid_argument("the background rms is 0 (a noise-free or constant frame?): give a fixed threshold "
                                "(threshold_mode fixed, --threshold-dn)");
  const int W = img.width(), H = img.height(), ox = img.origin_x(), oy = img.origin_y();

  // Non-finite pixels (dead, masked) are replaced by the global level for
  // detection and count as background for measurements.
  const bool all_finite = bg.nonfinite_px == 0;
  ImageF cleaned;
  if (!all_finite) {
    cleaned = img;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        if (!std::isfinite(cleaned.row(y)[x])) cleaned.row(y)[x] = float(bg.global_level);
  }
  const ImageF& src = all_finite ? img : cleaned;

  // One pass over the rows: the filtered image (vertical taps, then
  // horizontal; renormalised where the kernel leaves the frame), minus the
  // level, against the threshold; the detected pixels as runs.
  const std::vector<float> taps = filter_taps(p.filter_fwhm_px);
  const int r = int(taps.size() / 2);
  const bool fixed = p.threshold_mode == ThresholdMode::Fixed;
  const double k = p.k_sigma, t_fixed = p.threshold_dn;
  std::vector<RowRuns> rows(static_cast<std::size_t>(H));
  starsim::parallel_for(tbb::blocked_range<int>(0, H, 16), [&](const tbb::blocked_range<int>& range) {
    std::vector<float> vert(std::size_t(W + 2 * r)), conv(static_cast<std::size_t>(W)),
        lev(static_cast<std::size_t>(W)), rms(static_cast<std::size_t>(W));
    for (int y = range.begin(); y < range.end(); ++y) {
      float* v = vert.data() + r;
      if (r == 0) {
        std::copy(src.row(y), src.row(y) + W, v);
      } else {
        float norm = 0;
        for (int i = std::max(-r, -y); i <= std::min(r, H - 1 - y); ++i) norm += taps[std::size_t(i + r)];
        std::fill(v, v + W, 0.f);
        for (int i = std::max(-r, -y); i <= std::min(r, H - 1 - y); ++i) {
          const float w = taps[std::size_t(i + r)] / norm;
          const float* f = src.row(y + i);
          for (int x = 0; x < W; ++x) v[x] += w * f[x];
        }
      }
      if (r == 0) {
        std::copy(v, v + W, conv.begin());
      } else {
        auto edge = [&](int x) {
          float acc = 0, norm = 0;
          for (int i = std::max(-r, -x); i <= std::min(r, W - 1 - x); ++i) {
            acc += taps[std::size_t(i + r)] * v[x + i];
            norm += taps[std::size_t(i + r)];
          }
          conv[std::size_t(x)] = acc / norm;
        };
        for (int x = 0; x < std::min(r, W); ++x) edge(x);
        std::fill(conv.begin() + std::min(r, W), conv.begin() + std::max(W - r, std::min(r, W)), 0.f);
        for (int i = -r; i <= r; ++i) {  // the interior, one tap at a time (vectorised)
          const float w = taps[std::size_t(i + r)];
          for (int x = r; x < W - r; ++x) conv[std::size_t(x)] += w * v[x + i];
        }
        for (int x = std::max(W - r, std::min(r, W)); x < W; ++x) edge(x);
      }
      BackgroundRow(bg, y).eval(0, W, lev.data(), rms.data());
      RowRuns& rr = rows[std::size_t(y)];
      int x = 0;
      auto above = [&](int i) {
        const float d = conv[std::size_t(i)] - lev[std::size_t(i)];
        return fixed ? d >= t_fixed : d >= k * rms[std::size_t(i)];
      };
      while (x < W) {
        if (!above(x)) {
          ++x;
          continue;
        }
        Run run{x, x, rr.det.size()};
        while (x < W && above(x)) {
          rr.det.push_back(conv[std::size_t(x)] - lev[std::size_t(x)]);
          rr.level.push_back(lev[std::size_t(x)]);
          rr.rms.push_back(rms[std::size_t(x)]);
          run.x1 = x++;
        }
        rr.runs.push_back(run);
      }
    }
  });

  // 8-connected components of the runs: union-find, runs in raster order.
  std::vector<std::size_t> row_first(static_cast<std::size_t>(H) + 1, 0);
  for (int y = 0; y < H; ++y) row_first[std::size_t(y) + 1] = row_first[std::size_t(y)] + rows[std::size_t(y)].runs.size();
  const std::size_t R = row_first.back();
  std::vector<std::size_t> parent(R);
  for (std::size_t i = 0; i < R; ++i) parent[i] = i;
  auto find = [&](std::size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (int y = 1; y < H; ++y) {
    const auto &prev = rows[std::size_t(y) - 1].runs, &cur = rows[std::size_t(y)].runs;
    std::size_t i = 0;
    for (std::size_t c = 0; c < cur.size(); ++c) {
      while (i < prev.size() && prev[i].x1 + 1 < cur[c].x0) ++i;
      for (std::size_t j = i; j < prev.size() && prev[j].x0 <= cur[c].x1 + 1; ++j) {
        const std::size_t a = find(row_first[std::size_t(y)] + c), b = find(row_first[std::size_t(y) - 1] + j);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
      }
    }
  }
  // Blobs numbered by their first run (raster order of the first pixel).
  std::vector<int> blob_of_root(R, -1);
  std::vector<std::vector<std::pair<int, std::size_t>>> blob_runs;  // (row, run index)
  std::vector<int> area;
  for (int y = 0; y < H; ++y)
    for (std::size_t c = 0; c < rows[std::size_t(y)].runs.size(); ++c) {
      const std::size_t root = find(row_first[std::size_t(y)] + c);
      if (blob_of_root[root] < 0) {
        blob_of_root[root] = int(blob_runs.size());
        blob_runs.emplace_back();
        area.push_back(0);
      }
      const int b = blob_of_root[root];
      blob_runs[std::size_t(b)].push_back({y, c});
      const Run& run = rows[std::size_t(y)].runs[c];
      area[std::size_t(b)] += run.x1 - run.x0 + 1;
    }
  std::vector<std::size_t> accepted;
  for (std::size_t b = 0; b < blob_runs.size(); ++b) {
    if (area[b] < p.min_area_px) {
      ++out.rejected_small;
      continue;
    }
    if (p.max_area_px > 0 && area[b] > p.max_area_px) {
      ++out.rejected_large;
      continue;
    }
    accepted.push_back(b);
  }
  out.blobs = int(accepted.size());

  // Deblending, per blob in parallel; the sources of each blob in their order.
  DeblendParams dp = p.deblend;
  dp.min_area_px = std::min(p.min_area_px, 3);  // SExtractor's branches: min(DETECT_MINAREA, 3) px
  std::vector<std::vector<Pending>> per_blob(accepted.size());
  starsim::parallel_for(std::size_t(0), accepted.size(), [&](std::size_t a) {
    std::vector<Pix> pix;
    for (const auto& [y, c] : blob_runs[accepted[a]]) {
      const RowRuns& rr = rows[std::size_t(y)];
      const Run& run = rr.runs[c];
      const float* f = img.row(y);
      for (int x = run.x0; x <= run.x1; ++x) {
        const std::size_t i = run.first + std::size_t(x - run.x0);
        const float fv = std::isfinite(f[x]) ? f[x] : rr.level[i];
        pix.push_back({x, y, fv, fv - rr.level[i], rr.det[i], rr.level[i], rr.rms[i]});
      }
    }
    std::vector<BlobPixel> bp(pix.size());
    for (std::size_t i = 0; i < pix.size(); ++i)
      bp[i] = {pix[i].x, pix[i].y, double(pix[i].v), double(pix[i].det) / (fixed ? 1.0 : double(pix[i].rms))};
    const DeblendResult d = deblend(bp, fixed ? t_fixed : k, dp);
    auto& srcs = per_blob[a];
    srcs.resize(std::size_t(d.sources));
    for (std::size_t i = 0; i < pix.size(); ++i) srcs[std::size_t(d.owner[i])].pixels.push_back(pix[i]);
    for (auto& s : srcs) {
      s.blob = int(a);
      s.blob_sources = d.sources;
    }
  });
  std::vector<Pending> pending;
  for (auto& v : per_blob) {
    if (v.size() > 1) ++out.deblended_blobs;
    for (auto& s : v)
      if (!s.pixels.empty()) pending.push_back(std::move(s));
  }

  // Which source owns a pixel (frame index -> source + 1), for masking neighbours.
  std::vector<std::pair<std::int64_t, int>> owner;
  for (std::size_t s = 0; s < pending.size(); ++s)
    for (const Pix& q : pending[s].pixels) owner.push_back({std::int64_t(q.y) * W + q.x, int(s) + 1});
  std::sort(owner.begin(), owner.end());
  auto owner_of = [&](int x, int y) {
    const std::int64_t key = std::int64_t(y) * W + x;
    const auto it = std::lower_bound(owner.begin(), owner.end(), std::pair<std::int64_t, int>{key, 0});
    return it != owner.end() && it->first == key ? it->second : 0;
  };

  const double gain_dn_per_e = std::isnan(p.gain_e_per_dn) ? 0.0 : 1.0 / p.gain_e_per_dn;
  std::vector<Source> srcs(pending.size());
  starsim::parallel_for(std::size_t(0), pending.size(), [&](std::size_t s) {
    // Isophotal measurements.
    Source& o = srcs[s];
    const auto& pix = pending[s].pixels;
    double sw = 0, sx = 0, sy = 0, flux = 0, var = 0, peak = -std::numeric_limits<double>::infinity();
    int x0 = W, y0 = H, x1 = -1, y1 = -1;
    const Pix* top = &pix.front();
    bool sat = false;
    for (const Pix& q : pix) {
      if (q.f > peak) {  // raster order: the first of equal peaks
        peak = q.f;
        top = &q;
      }
      flux += q.v;
      var += double(q.rms) * q.rms + gain_dn_per_e * std::max(double(q.v), 0.0);
      if (q.v > 0) {
        sw += q.v;
        sx += double(q.v) * q.x;
        sy += double(q.v) * q.y;
      }
      sat = sat || q.f >= p.saturation_dn;
      x0 = std::min(x0, q.x);
      y0 = std::min(y0, q.y);
      x1 = std::max(x1, q.x);
      y1 = std::max(y1, q.y);
    }
    o.x_iso = ox + (sw > 0 ? sx / sw : top->x);
    o.y_iso = oy + (sw > 0 ? sy / sw : top->y);
    o.flux_dn = flux;
    o.flux_sigma_dn = std::sqrt(var);
    o.peak_dn = peak;
    o.peak_x = ox + top->x;
    o.peak_y = oy + top->y;
    o.area_px = int(pix.size());
    o.bbox = {ox + x0, oy + y0, x1 - x0 + 1, y1 - y0 + 1};
    o.background_dn = top->level;
    o.rms_dn = top->rms;
    o.blob = pending[s].blob;
    o.blob_sources = pending[s].blob_sources;
    if (sat) o.flags |= kSourceSaturated;
    if (x0 == 0 || y0 == 0 || x1 == W - 1 || y1 == H - 1) o.flags |= kSourceFrameEdge;
    if (o.blob_sources > 1) o.flags |= kSourceDeblended;

    // The centroid on a background-subtracted cutout, other sources masked to 0.
    const Window roi = Window{o.bbox.x0 - p.roi_margin_px, o.bbox.y0 - p.roi_margin_px,
                              o.bbox.width + 2 * p.roi_margin_px, o.bbox.height + 2 * p.roi_margin_px}
                           .intersect(img.window());
    ImageF cut(roi.width, roi.height, 0.f, roi.x0, roi.y0);
    std::vector<float> lev(static_cast<std::size_t>(roi.width));
    bool masked = false;
    for (int j = 0; j < roi.height; ++j) {
      const int fy = roi.y0 - oy + j, fx0 = roi.x0 - ox;
      BackgroundRow(bg, fy).eval(fx0, roi.width, lev.data(), nullptr);
      const float* f = img.row(fy);
      float* c = cut.row(j);
      for (int i = 0; i < roi.width; ++i) {
        const int w = owner_of(fx0 + i, fy);
        if ((w != 0 && w != int(s) + 1) || !std::isfinite(f[fx0 + i])) {
          c[i] = 0.f;
          masked = masked || w != 0;
        } else {
          c[i] = f[fx0 + i] - lev[std::size_t(i)];
        }
      }
    }
    if (masked) o.flags |= kSourceMaskedNeighbour;
    NoiseModel nm;
    nm.gain_e_per_dn = std::isnan(p.gain_e_per_dn) ? 1e300 : p.gain_e_per_dn;
    nm.offset_dn = 0.0;
    nm.read_noise_dn = std::max(o.rms_dn, 1e-12);
    nm.quantization_dn2 = 0.0;
    nm.saturation_dn = p.saturation_dn - o.background_dn;
    const double thr = fixed ? t_fixed : k * o.rms_dn;
    const auto c = make_centroider(localise(p.centroider, thr, nm))->compute(cut, roi);
    o.centroid = c;
    if (c.ok()) {
      o.x = c.x;
      o.y = c.y;
      o.sigma_x = c.sigma_x;
      o.sigma_y = c.sigma_y;
    } else {
      o.flags |= kSourceCentroidFailed;
      o.x = o.x_iso;
      o.y = o.y_iso;
      o.sigma_x = o.sigma_y = std::numeric_limits<double>::quiet_NaN();
    }
  });

  std::vector<std::size_t> order(srcs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (srcs[a].flux_dn != srcs[b].flux_dn) return srcs[a].flux_dn > srcs[b].flux_dn;
    return srcs[a].peak_y != srcs[b].peak_y ? srcs[a].peak_y < srcs[b].peak_y : srcs[a].peak_x < srcs[b].peak_x;
  });
  out.sources.reserve(srcs.size());
  for (std::size_t i : order) {
    out.sources.push_back(srcs[i]);
    out.sources.back().id = int(out.sources.size()) - 1;
  }
  return out;
}

}  // namespace starsim::analysis
