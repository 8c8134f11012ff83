// starsim extract (extract_run.h).
#include "starsim/experiments/extract_run.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "starsim/analysis/compensation_json.h"
#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/io/fits.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/table.h"
#include "text_util.h"

namespace starsim::experiments {

namespace fs = std::filesystem;
using analysis::Source;

analysis::CentroiderParams parse_centroider_option(const std::string& text) {
  const bool file = text.size() > 5 && text.substr(text.size() - 5) == ".json";
  try {
    if (file) return analysis::centroider_params_from_json(analysis::load_json_file(text));
    nlohmann::json j{{"method", text}};
    if (text == "gauss_fit") {  // the background is known from the map (extract.h)
      j["fit_background"] = false;
      j["background_dn"] = 0.0;
    }
    return analysis::centroider_params_from_json(j);
  } catch (const ParamError& e) {
    throw InputError((file ? text : "--centroider") + ": key '" + e.key() + "': " + e.reason());
  } catch (const nlohmann::json::exception& e) {
    throw InputError((file ? text : "--centroider") + ": " + e.what());
  }
}

io::Table source_table(const std::vector<Source>& src, const std::vector<analysis::Point2>* corrected) {
  using io::ColumnType;
  std::vector<io::Column> cols = {{"id", "", ColumnType::Integer},      {"x", "px", ColumnType::Real},
                                  {"y", "px", ColumnType::Real},        {"sigma_x", "px", ColumnType::Real},
                                  {"sigma_y", "px", ColumnType::Real}};
  if (corrected) {
    cols.push_back({"x_corrected", "px", ColumnType::Real});
    cols.push_back({"y_corrected", "px", ColumnType::Real});
  }
  for (io::Column c : std::vector<io::Column>{{"x_iso", "px", ColumnType::Real},
                                              {"y_iso", "px", ColumnType::Real},
                                              {"flux_dn", "DN", ColumnType::Real},
                                              {"flux_sigma_dn", "DN", ColumnType::Real},
                                              {"snr", "", ColumnType::Real},
                                              {"peak_dn", "DN", ColumnType::Real},
                                              {"peak_x", "px", ColumnType::Integer},
                                              {"peak_y", "px", ColumnType::Integer},
                                              {"area_px", "px", ColumnType::Integer},
                                              {"bbox_x0", "px", ColumnType::Integer},
                                              {"bbox_y0", "px", ColumnType::Integer},
                                              {"bbox_width", "px", ColumnType::Integer},
                                              {"bbox_height", "px", ColumnType::Integer},
                                              {"background_dn", "DN", ColumnType::Real},
                                              {"rms_dn", "DN", ColumnType::Real},
                                              {"blob", "", ColumnType::Integer},
                                              {"blob_sources", "", ColumnType::Integer},
                                              {"flags", "", ColumnType::Integer},
                                              {"centroid_flags", "", ColumnType::Integer},
                                              {"flags_text", "", ColumnType::Text}})
    cols.push_back(c);
  io::Table t("SOURCES", cols);
  for (std::size_t i = 0; i < src.size(); ++i) {
    const Source& s = src[i];
    std::vector<io::Cell> row = {std::int64_t(s.id), s.x, s.y, s.sigma_x, s.sigma_y};
    if (corrected) {
      row.push_back((*corrected)[i].x);
      row.push_back((*corrected)[i].y);
    }
    std::string text = analysis::describe_source_flags(s.flags);
    if (s.centroid.flags) {
      const std::string c = analysis::describe_centroid_flags(s.centroid.flags);
      text = (text == "ok" ? "" : text + ", ") + "centroid: " + c;
    }
    for (io::Cell c : std::vector<io::Cell>{s.x_iso,
                                            s.y_iso,
                                            s.flux_dn,
                                            s.flux_sigma_dn,
                                            s.snr(),
                                            s.peak_dn,
                                            std::int64_t(s.peak_x),
                                            std::int64_t(s.peak_y),
                                            std::int64_t(s.area_px),
                                            std::int64_t(s.bbox.x0),
                                            std::int64_t(s.bbox.y0),
                                            std::int64_t(s.bbox.width),
                                            std::int64_t(s.bbox.height),
                                            s.background_dn,
                                            s.rms_dn,
                                            std::int64_t(s.blob),
                                            std::int64_t(s.blob_sources),
                                            std::int64_t(s.flags),
                                            std::int64_t(s.centroid.flags),
                                            text})
      row.push_back(std::move(c));
    t.add_row(std::move(row));
  }
  return t;
}

namespace {

// The frame's name without its extension (both of a tile-compressed .fits.fz).
std::string stem_of(const fs::path& p) {
  const std::string ext = p.extension().string();
  const fs::path stem = p.stem();
  return (ext == ".fz" || ext == ".FZ") ? stem.stem().string() : stem.string();
}

// Everything refused before the output folder is opened: the parameters
// (named as the command line spells them), the frames, the model file.
std::optional<analysis::LoadedSet> check_inputs(const ExtractOptions& opt) {
  try {
    opt.params.validate();
  } catch (const ParamError& e) {
    // Named as the command line spells it.
    static const std::map<std::string, std::string> option{
        {"k_sigma", "--k-sigma"},         {"threshold_dn", "--threshold-dn"},     {"filter_fwhm_px", "--filter-fwhm"},
        {"box_px", "--box"},              {"filter_boxes", "--filter-boxes"},     {"min_area_px", "--min-area"},
        {"max_area_px", "--max-area"},    {"nthresh", "--deblend-nthresh"},       {"min_cont", "--deblend-mincont"},
        {"roi_margin_px", "--roi-margin"}, {"gain_e_per_dn", "--gain"},           {"saturation_dn", "--saturation"}};
    const auto it = option.find(e.key());
    throw InputError("extract: " + (it == option.end() ? e.key() : it->second + " (" + e.key() + ")") + ": " +
                     e.reason());
  }
  std::map<std::string, std::string> stems;
  for (const auto& f : opt.frames) {
    if (!io::is_frame_file(f)) io::frame_format(f);  // InputError naming the file and the known types
    require_regular_file(f, "frame");  // "no such file", or what it is instead (a folder, a FIFO)
    const std::string s = stem_of(f);
    if (auto [it, fresh] = stems.emplace(s, f); !fresh)
      throw InputError(f + ": same name as " + it->second + " (outputs are named after the frame: " + s +
                       ".sources.csv)");
  }
  std::optional<analysis::LoadedSet> model;
  if (!opt.model_json.empty()) {
    try {
      model = analysis::correction_set_from_json(analysis::load_json_file(opt.model_json));
    } catch (const ParamError& e) {
      throw InputError(opt.model_json + ": key '" + e.key() + "': " + e.reason());
    } catch (const nlohmann::json::exception& e) {
      throw InputError(opt.model_json + ": " + e.what());
    }
  }

  return model;
}

// A frame's parameters: its header's GAIN and SATURATE unless given; a
// warning for non-finite pixels.
analysis::ExtractParams frame_params(const ExtractOptions& opt, const std::string& f, const io::FrameFile& ff) {
  analysis::ExtractParams p = opt.params;
  if (!opt.gain_given && ff.meta.gain_e_per_dn) {
    const double g = *ff.meta.gain_e_per_dn;
    if (!(std::isfinite(g) && g > 0))
      throw InputError(f + ": header key 'GAIN': " + detail::round_trip(g) +
                       " is not a gain (must be > 0 e-/DN): give --gain to use another");
    p.gain_e_per_dn = g;
  }
  if (!opt.saturation_given && ff.meta.saturate_dn) {
    const double s = *ff.meta.saturate_dn;
    if (!(s > 0))
      throw InputError(f + ": header key 'SATURATE': " + detail::round_trip(s) +
                       " is not a saturation level (must be > 0 DN): give --saturation to use another");
    p.saturation_dn = s;
  }
  {
    std::size_t bad = 0;
    for (int y = 0; y < ff.image.height(); ++y) {
      const float* r = ff.image.row(y);
      for (int x = 0; x < ff.image.width(); ++x) bad += !std::isfinite(r[x]);
    }
    if (bad)
      opt.monitor.warning(f + ": " + std::to_string(bad) + " pixel(s) are not finite (inf or NaN): check the frame");
  }
  return p;
}

// extract.json: the settings used.
nlohmann::json settings_json(const ExtractOptions& opt) {
  const auto& p = opt.params;
  return {
      {"format", "starsim.extract"},
      {"version", 1},
      {"convention", "0-based, pixel centre at integer, x=column, y=row"},
      {"background", {{"box_px", p.background.box_px}, {"filter_boxes", p.background.filter_boxes},
                      {"clip_sigma", p.background.clip_sigma}}},
      {"threshold_mode", p.threshold_mode == analysis::ThresholdMode::Fixed ? "fixed" : "sigma"},
      {"k_sigma", p.k_sigma},
      {"threshold_dn", p.threshold_dn},
      {"filter_fwhm_px", p.filter_fwhm_px},
      {"min_area_px", p.min_area_px},
      {"max_area_px", p.max_area_px},
      {"deblend", {{"nthresh", p.deblend.nthresh}, {"min_cont", p.deblend.min_cont}}},
      {"roi_margin_px", p.roi_margin_px},
      {"centroider", analysis::to_json(p.centroider)},
      {"gain_e_per_dn", opt.gain_given ? nlohmann::json(p.gain_e_per_dn) : nlohmann::json("from the frame")},
      {"saturation_dn", opt.saturation_given ? nlohmann::json(p.saturation_dn) : nlohmann::json("from the frame")},
      {"model", opt.model_json.empty() ? nlohmann::json() : nlohmann::json(fs::path(opt.model_json).filename().string())},
      {"frames", opt.frames.size()}};
}

}  // namespace

std::string run_extract(const ExtractOptions& opt) {
  if (opt.frames.empty()) throw InputError("extract: no frame given (starsim extract FRAME... --out DIR)");
  if (opt.out_dir.empty()) throw InputError("extract: --out FOLDER is required");
  const std::optional<analysis::LoadedSet> model = check_inputs(opt);

  io::OutputDir dir(opt.out_dir, {opt.force, "extract"});
  using io::ColumnType;
  io::Table frames("frames", {{"frame", "", ColumnType::Text},
                              {"width", "px", ColumnType::Integer},
                              {"height", "px", ColumnType::Integer},
                              {"sources", "", ColumnType::Integer},
                              {"blobs", "", ColumnType::Integer},
                              {"deblended_blobs", "", ColumnType::Integer},
                              {"saturated", "", ColumnType::Integer},
                              {"centroid_failed", "", ColumnType::Integer},
                              {"background_dn", "DN", ColumnType::Real},
                              {"rms_dn", "DN", ColumnType::Real},
                              {"gain_e_per_dn", "e-/DN", ColumnType::Real},
                              {"saturation_dn", "DN", ColumnType::Real}});
  std::ostringstream summary;
  bool warned_gain = false;
  for (std::size_t k = 0; k < opt.frames.size(); ++k) {
    const std::string& f = opt.frames[k];
    opt.monitor.progress("frames", k, opt.frames.size());
    const io::FrameFile ff = io::read_frame_file(f);
    const analysis::ExtractParams p = frame_params(opt, f, ff);
    analysis::Extraction ex;
    try {
      ex = analysis::extract(ff.image, p);
    } catch (const std::invalid_argument& e) {
      throw InputError(f + ": " + e.what());
    }
    if (std::isnan(p.gain_e_per_dn) && !warned_gain) {
      opt.monitor.warning(f + ": no gain (FITS GAIN or --gain): the uncertainties hold the background noise only");
      warned_gain = true;
    }
    std::vector<analysis::Point2> corr;
    if (model) {
      std::vector<analysis::Point2> pts(ex.sources.size());
      for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = {ex.sources[i].x, ex.sources[i].y};
      try {
        corr = analysis::compensate(model->set, pts);
      } catch (const ParamError& e) {
        throw InputError(opt.model_json + ": key '" + e.key() + "': " + e.reason());
      }
    }
    const io::Table t = source_table(ex.sources, model ? &corr : nullptr);
    const std::string stem = stem_of(f);
    dir.write_table(stem + ".sources.csv", t);
    std::vector<io::FitsKeyword> keys = {
        {"FILENAME", 0, fs::path(f).filename().string(), "frame the sources were extracted from"},
        {"BACKGRND", ex.background.global_level, "", "[DN] global background (median of the mesh)"},
        {"BACKRMS", ex.background.global_rms, "", "[DN] global background rms"},
        {"NSOURCES", double(ex.sources.size()), "", "sources", true}};
    if (!std::isnan(p.gain_e_per_dn)) keys.push_back({"GAIN", p.gain_e_per_dn, "", "[e-/ADU] gain used"});
    if (model) keys.push_back({"MODEL", 0, fs::path(opt.model_json).filename().string(), "compensation model applied"});
    io::write_fits_table(dir.path(stem + ".sources.fits"), t, keys);
    int sat = 0, failed = 0;
    for (const auto& s : ex.sources) {
      sat += (s.flags & analysis::kSourceSaturated) != 0;
      failed += (s.flags & analysis::kSourceCentroidFailed) != 0;
    }
    frames.add_row({fs::path(f).filename().string(), std::int64_t(ff.image.width()), std::int64_t(ff.image.height()),
                    std::int64_t(ex.sources.size()), std::int64_t(ex.blobs), std::int64_t(ex.deblended_blobs),
                    std::int64_t(sat), std::int64_t(failed), ex.background.global_level, ex.background.global_rms,
                    p.gain_e_per_dn, p.saturation_dn});
    summary << f << ": " << ex.sources.size() << " sources (" << ex.deblended_blobs << " blobs deblended, " << sat
            << " saturated), background " << ex.background.global_level << " +- " << ex.background.global_rms
            << " DN -> " << (fs::path(opt.out_dir) / (stem + ".sources.csv")).string() << "\n";
  }
  opt.monitor.progress("frames", opt.frames.size(), opt.frames.size());
  dir.write_table("frames.csv", frames);

  io::write_text_atomic(dir.path("extract.json"), settings_json(opt).dump(2) + "\n");
  dir.commit();
  return summary.str();
}

}  // namespace starsim::experiments
