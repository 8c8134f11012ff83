// Conversions and call reporting shared by the bindings (convert.h).
#include "convert.h"

#include <tbb/global_control.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/core/parallel.h"

namespace pystarsim {

py::array_t<double> to_array(std::vector<double>&& v) {
  auto* owner = new std::vector<double>(std::move(v));
  py::capsule base(owner, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  return py::array_t<double>({py::ssize_t(owner->size())}, {py::ssize_t(sizeof(double))}, owner->data(), base);
}
py::array_t<double> to_array(const std::vector<double>& v) { return to_array(std::vector<double>(v)); }

py::dict table_columns(const starsim::io::Table& t) {
  using starsim::io::ColumnType;
  py::dict d;
  const auto& cols = t.columns();
  for (std::size_t c = 0; c < cols.size(); ++c) {
    const py::ssize_t n = py::ssize_t(t.rows());
    if (cols[c].type == ColumnType::Text) {
      py::list l;
      for (std::size_t r = 0; r < t.rows(); ++r) l.append(std::get<std::string>(t.row(r)[c]));
      d[cols[c].name.c_str()] = l;
    } else if (cols[c].type == ColumnType::Integer) {
      py::array_t<std::int64_t> a{n};
      for (std::size_t r = 0; r < t.rows(); ++r) a.mutable_at(py::ssize_t(r)) = std::get<std::int64_t>(t.row(r)[c]);
      d[cols[c].name.c_str()] = a;
    } else {
      std::vector<double> v(t.rows());
      for (std::size_t r = 0; r < t.rows(); ++r) v[r] = std::get<double>(t.row(r)[c]);
      d[cols[c].name.c_str()] = to_array(std::move(v));
    }
  }
  return d;
}

namespace {
// forcecast would keep only the real part of a complex array (and turn text
// into NaN-free garbage): such arrays are refused by their kind.
void refuse_non_real(const py::handle& h, const char* what) {
  if (!py::isinstance<py::array>(h)) return;
  const char kind = py::reinterpret_borrow<py::array>(h).dtype().kind();
  if (kind == 'c')
    throw py::type_error(std::string(what) + ": a complex array has no pixel values: give its real part or its abs()");
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
    throw py::type_error(std::string(what) + ": expected an array of numbers, got dtype kind '" + kind + "'");
}

template <class T>
starsim::Image<T> to_image(const py::handle& h, int ox, int oy, const char* what) {
  refuse_non_real(h, what);
  auto a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a) throw py::type_error(std::string(what) + ": expected a 2-D array of numbers");
  if (a.ndim() != 2)
    throw py::value_error(std::string(what) + ": expected a 2-D array (rows, columns), got " +
                          std::to_string(a.ndim()) + " dimensions");
  if (a.shape(0) > (1 << 30) || a.shape(1) > (1 << 30)) throw py::value_error(std::string(what) + ": too large");
  starsim::Image<T> img(int(a.shape(1)), int(a.shape(0)), T{}, ox, oy);
  if (img.size()) std::memcpy(img.data(), a.data(), img.size() * sizeof(T));
  return img;
}
}  // namespace

starsim::ImageF to_image_f(const py::handle& a, int ox, int oy, const char* what) { return to_image<float>(a, ox, oy, what); }
starsim::ImageD to_image_d(const py::handle& a, int ox, int oy, const char* what) { return to_image<double>(a, ox, oy, what); }

std::vector<double> to_vector(const py::handle& h, const char* what) {
  refuse_non_real(h, what);
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a) throw py::type_error(std::string(what) + ": expected a sequence of numbers");
  if (a.ndim() > 1) throw py::value_error(std::string(what) + ": expected a 1-D sequence");
  return std::vector<double>(a.data(), a.data() + a.size());
}
std::optional<std::vector<double>> to_optional_vector(const py::handle& h, const char* what) {
  if (h.is_none()) return std::nullopt;
  return to_vector(h, what);
}

// ------------------------------------------------------------------ TOML
namespace {
std::string type_name(const py::handle& v) { return py::str(py::type::of(v).attr("__name__")); }

std::unique_ptr<toml::node> to_toml_node(const py::handle& v, const std::string& source, const std::string& path,
                                         int depth = 0);

// Dicts and lists nested deeper than this are refused (a dict that holds
// itself would recurse forever); a scenario nests 4 levels, TOML stops at 256.
constexpr int kMaxDictDepth = 64;
void check_depth(int depth, const std::string& source, const std::string& path) {
  if (depth > kMaxDictDepth)
    throw starsim::InputError(source + ": key '" + path.substr(0, 80) + (path.size() > 80 ? "...'" : "'") +
                              ": nested deeper than " + std::to_string(kMaxDictDepth) +
                              " levels (a dict or list that contains itself?)");
}

toml::table table_of(const py::handle& d, const std::string& source, const std::string& path, int depth = 0) {
  check_depth(depth, source, path);
  if (!py::isinstance<py::dict>(d))
    throw starsim::InputError(source + (path.empty() ? "" : ": key '" + path + "'") + ": expected a dict, got " +
                              type_name(d));
  toml::table t;
  for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(d)) {
    if (!py::isinstance<py::str>(k)) throw starsim::InputError(source + ": keys must be strings, got " + type_name(k));
    const std::string key = k.cast<std::string>();
    if (v.is_none()) continue;  // None: the key is left at its default
    t.insert_or_assign(key, std::move(*to_toml_node(v, source, path.empty() ? key : path + "." + key, depth + 1)));
  }
  return t;
}

std::unique_ptr<toml::node> to_toml_node(const py::handle& v, const std::string& source, const std::string& path,
                                         int depth) {
  check_depth(depth, source, path);
  if (py::isinstance<py::bool_>(v)) return std::make_unique<toml::value<bool>>(v.cast<bool>());
  if (py::isinstance<py::int_>(v)) {
    try {
      return std::make_unique<toml::value<std::int64_t>>(v.cast<std::int64_t>());
    } catch (const py::cast_error&) {
      throw starsim::InputError(source + ": key '" + path + "': integer out of the 64-bit range");
    }
  }
  if (py::isinstance<py::float_>(v)) return std::make_unique<toml::value<double>>(v.cast<double>());
  if (py::isinstance<py::str>(v)) return std::make_unique<toml::value<std::string>>(v.cast<std::string>());
  if (py::isinstance<py::dict>(v)) return std::make_unique<toml::table>(table_of(v, source, path, depth));
  // numpy scalars (0-d): their Python value
  if (py::hasattr(v, "dtype") && py::hasattr(v, "item") && py::len(v.attr("shape")) == 0)
    return to_toml_node(v.attr("item")(), source, path, depth);
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v) || py::hasattr(v, "tolist")) {
    py::object seq = py::hasattr(v, "tolist") ? v.attr("tolist")() : py::reinterpret_borrow<py::object>(v);
    auto arr = std::make_unique<toml::array>();
    std::size_t i = 0;
    for (const py::handle& e : seq)
      arr->push_back(*to_toml_node(e, source, path + "[" + std::to_string(i++) + "]", depth + 1));
    return arr;
  }
  throw starsim::InputError(source + ": key '" + path + "': a value of type " + type_name(v) +
                            " has no TOML form (use bool, int, float, str, list or dict)");
}
}  // namespace

toml::table to_toml_table(const py::handle& d, const std::string& source) { return table_of(d, source, ""); }

std::string to_toml_value_text(const py::handle& v, const std::string& key) {
  const std::string where = "set: key '" + key + "'";
  if (py::isinstance<py::dict>(v)) throw starsim::InputError(where + ": a table cannot be an override value; set its keys one by one");
  auto n = to_toml_node(v, "set", key);
  std::ostringstream os;
  if (auto* a = n->as_array()) os << *a;
  else if (auto* s = n->as_string()) os << *s;
  else if (auto* i = n->as_integer()) os << *i;
  else if (auto* f = n->as_floating_point()) os << *f;
  else if (auto* b = n->as_boolean()) os << *b;
  return os.str();
}

py::object from_toml(const toml::node& n) {
  if (auto* t = n.as_table()) {
    py::dict d;
    for (const auto& [k, v] : *t) d[py::str(std::string(k.str()))] = from_toml(v);
    return d;
  }
  if (auto* a = n.as_array()) {
    py::list l;
    for (const auto& e : *a) l.append(from_toml(e));
    return l;
  }
  if (auto* s = n.as_string()) return py::str(s->get());
  if (auto* i = n.as_integer()) return py::int_(i->get());
  if (auto* f = n.as_floating_point()) return py::float_(f->get());
  if (auto* b = n.as_boolean()) return py::bool_(b->get());
  std::ostringstream os;  // dates and times: their TOML text
  if (auto* d = n.as_date()) os << *d;
  else if (auto* tm = n.as_time()) os << *tm;
  else if (auto* dt = n.as_date_time()) os << *dt;
  return py::str(os.str());
}

// ------------------------------------------------------------------ JSON
nlohmann::json to_json(const py::handle& v, int depth) {
  if (depth > int(starsim::kMaxJsonDepth))
    throw starsim::InputError("<dict>: nested deeper than " + std::to_string(starsim::kMaxJsonDepth) +
                              " levels (a dict or list that contains itself?)");
  if (v.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>();
  if (py::isinstance<py::int_>(v)) return v.cast<long long>();
  if (py::isinstance<py::float_>(v)) {
    const double x = v.cast<double>();
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";  // the centroider form's spelling
    return x;
  }
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::dict>(v)) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [k, e] : py::reinterpret_borrow<py::dict>(v)) j[py::str(k).cast<std::string>()] = to_json(e, depth + 1);
    return j;
  }
  if (py::hasattr(v, "dtype") && py::hasattr(v, "item") && py::len(v.attr("shape")) == 0) return to_json(v.attr("item")(), depth);
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v) || py::hasattr(v, "tolist")) {
    py::object seq = py::hasattr(v, "tolist") ? v.attr("tolist")() : py::reinterpret_borrow<py::object>(v);
    nlohmann::json j = nlohmann::json::array();
    for (const py::handle& e : seq) j.push_back(to_json(e, depth + 1));
    return j;
  }
  throw py::type_error("a value of type " + type_name(v) + " has no JSON form");
}

py::object from_json(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return py::none();
    case nlohmann::json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(j.get<long long>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(j.get<unsigned long long>());
    case nlohmann::json::value_t::number_float: return py::float_(j.get<double>());
    case nlohmann::json::value_t::string: return py::str(j.get<std::string>());
    case nlohmann::json::value_t::array: {
      py::list l;
      for (const auto& e : j) l.append(from_json(e));
      return l;
    }
    case nlohmann::json::value_t::object: {
      py::dict d;
      for (const auto& [k, e] : j.items()) d[py::str(k)] = from_json(e);
      return d;
    }
    default: return py::none();
  }
}

std::vector<starsim::scene::Override> to_overrides(const py::handle& set, const py::handle& unset) {
  std::vector<starsim::scene::Override> out;
  if (!unset.is_none()) {
    if (py::isinstance<py::str>(unset)) throw py::type_error("unset: expected a list of keys, not a str");
    for (const py::handle& k : unset) out.push_back(starsim::scene::parse_unset(py::str(k).cast<std::string>()));
  }
  if (!set.is_none()) {
    if (!py::isinstance<py::dict>(set)) throw py::type_error("set: expected a dict of KEY: value");
    for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(set)) {
      const std::string key = py::str(k).cast<std::string>();
      starsim::scene::Override o;
      o.key = key;
      o.value = to_toml_value_text(v, key);
      // The same checks as --set KEY=VALUE (an empty key, '=' in the key, ...).
      out.push_back(starsim::scene::parse_override(o.key + "=" + o.value));
    }
  }
  return out;
}

// ------------------------------------------------------------------ reports
struct CallReport::State {
  std::string command;
  bool show = false;
  std::mutex mutex;
  std::vector<std::string> warnings;
  std::atomic<bool> interrupted{false};
  bool shown = false;
  std::string stage;
  std::chrono::steady_clock::time_point start{}, last{}, last_check{};
};

CallReport::CallReport(std::string command, const py::handle& progress) : st_(std::make_shared<State>()) {
  st_->command = std::move(command);
  if (progress.is_none()) {
    py::object err = py::module_::import("sys").attr("stderr");
    st_->show = !err.is_none() && py::hasattr(err, "isatty") && err.attr("isatty")().cast<bool>() &&
                ::isatty(2) == 1;
  } else {
    st_->show = progress.cast<bool>();
  }
}

starsim::Monitor CallReport::monitor() {
  starsim::Monitor m;
  auto st = st_;
  m.on_warning = [st](const std::string& line) {
    std::lock_guard<std::mutex> g(st->mutex);
    st->warnings.push_back(line);
  };
  m.on_progress = [st](std::string_view stage, std::uint64_t done, std::uint64_t total) {
    using clock = std::chrono::steady_clock;
    if (st->interrupted) throw Interrupted{};
    const auto now = clock::now();
    {
      std::lock_guard<std::mutex> g(st->mutex);
      // Ctrl-C: Python's handler runs in the main thread only; look at most every 50 ms.
      if (now - st->last_check > std::chrono::milliseconds(50)) {
        st->last_check = now;
        py::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) {
          PyErr_Clear();
          st->interrupted = true;
        }
      }
      if (!st->interrupted && st->show) {
        if (done == 0 || stage != st->stage) {
          st->stage = stage;
          st->start = now;
        }
        if (done == total || now - st->last >= std::chrono::milliseconds(200)) {
          st->last = now;
          const double t = std::chrono::duration<double>(now - st->start).count();
          const std::string line = starsim::progress_line("pystarsim " + st->command, stage, done, total, t);
          std::fprintf(stderr, "\r\033[K%s", line.c_str());
          std::fflush(stderr);
          st->shown = true;
        }
      }
    }
    if (st->interrupted) throw Interrupted{};
  };
  return m;
}

void CallReport::finish() {
  if (st_->shown) {
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
    st_->shown = false;
  }
  std::vector<std::string> w;
  {
    std::lock_guard<std::mutex> g(st_->mutex);
    w.swap(st_->warnings);
  }
  if (w.empty()) return;
  py::object category = py::module_::import("pystarsim._core").attr("StarsimWarning");
  for (const auto& line : w)
    if (PyErr_WarnEx(category.ptr(), line.c_str(), 2) != 0) throw py::error_already_set();
}

struct ThreadLimitImpl {
  std::optional<tbb::global_control> control;
};
ThreadLimit::ThreadLimit(const py::handle& threads) : impl_(std::make_unique<ThreadLimitImpl>()) {
  if (threads.is_none()) return;
  // The command line's check and message (--threads), on the value's text.
  const std::string text = py::isinstance<py::bool_>(threads) ? "bool" : py::str(threads).cast<std::string>();
  const int n = starsim::parse_thread_count(text, "threads=" + text);
  if (n > 0) impl_->control.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(n));
}
ThreadLimit::~ThreadLimit() = default;

std::uint64_t seed_value(const py::handle& seed) {
  if (!py::isinstance<py::int_>(seed) || py::isinstance<py::bool_>(seed))
    throw py::type_error("seed: an int is expected, not " + type_name(seed));
  const py::int_ v = py::reinterpret_borrow<py::int_>(seed);
  const py::int_ max(std::int64_t(9223372036854775807LL));
  if (v.attr("__lt__")(py::int_(0)).cast<bool>() || v.attr("__gt__")(max).cast<bool>())
    throw starsim::InputError("seed: must be in 0..9223372036854775807, got " + py::repr(v).cast<std::string>());
  return v.cast<std::uint64_t>();
}

}  // namespace pystarsim
