#include "starsim/scene/param_table.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/scene/scenario.h"

namespace starsim::scene {

const toml::table ParamTable::empty_{};

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> d(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) d[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t prev = d[0];
    d[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cur = d[j];
      d[j] = std::min({d[j] + 1, d[j - 1] + 1, prev + (a[i - 1] == b[j - 1] ? 0 : 1)});
      prev = cur;
    }
  }
  return d[b.size()];
}

}  // namespace

const char* toml_type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

namespace {
KeyCensus* census = nullptr;

// "microstep.run[3].name" -> "microstep.run.name".
std::string without_indices(const std::string& path) {
  std::string out;
  int depth = 0;
  for (char c : path) {
    if (c == '[') ++depth;
    else if (c == ']') --depth;
    else if (depth == 0) out += c;
  }
  return out;
}

void note_key(const std::string& qualified, bool table) {
  if (census) (table ? census->tables : census->values).insert(without_indices(qualified));
}
}  // namespace

void set_key_census(KeyCensus* c) { census = c; }

toml::table parse_toml(const std::string& text, const std::string& file) {
  try {
    return toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << file << ":" << e.source().begin.line << ": malformed TOML: " << e.description();
    throw InputError(os.str());
  }
}

ParamTable::ParamTable(const toml::table& root, std::string file, std::map<const toml::node*, std::string> origins)
    : tbl_(&root), path_(), ctx_(std::make_shared<Context>()) {
  ctx_->file = std::move(file);
  ctx_->origins = std::move(origins);
}

ParamTable::ParamTable(const Document& doc, std::string file) : ParamTable(doc.root, std::move(file), doc.origins) {
  ctx_->optional_sections = doc.sensor_sections;
}

std::string ParamTable::origin_of(const toml::node& n, std::size_t line) const {
  if (const auto it = ctx_->origins.find(&n); it != ctx_->origins.end()) return it->second;
  return line > 0 ? ctx_->file + ":" + std::to_string(line) : ctx_->file;
}

std::string ParamTable::qualified(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

std::string ParamTable::where(const std::string& key) const {
  const toml::node* n = key.empty() ? nullptr : tbl_->get(key);
  if (n) return origin_of(*n, n->source().begin.line);
  return origin_of(*tbl_, tbl_->source().begin.line);
}

void ParamTable::fail(const std::string& key, const std::string& reason) const {
  // A misspelt key in this table is often why a value is missing or wrong:
  // name it now (check_unused() would only run after this error).
  std::string hint;
  const auto it = ctx_->known.find(tbl_);
  for (auto&& [k, v] : *tbl_) {
    if (ctx_->used.count(&v) || !hint.empty()) continue;
    const std::string name(k.str());
    if (it != ctx_->known.end() && it->second.count(name)) continue;
    std::vector<std::string> cands{key};
    if (it != ctx_->known.end()) cands.insert(cands.end(), it->second.begin(), it->second.end());
    for (const auto& c : cands)
      if (!tbl_->contains(c) && edit_distance(name, c) <= 2) {
        hint = " (" + origin_of(v, k.source().begin.line) + " has the unknown key '" + name +
               "': did you mean '" + c + "'?)";
        break;
      }
  }
  throw InputError(where(key) + ": key '" + qualified(key) + "': " + reason + hint);
}

const toml::node* ParamTable::lookup(const std::string& key) const {
  ctx_->known[tbl_].insert(key);
  note_key(qualified(key), false);
  const toml::node* n = tbl_->get(key);
  if (n) ctx_->used.insert(n);
  return n;
}

std::optional<double> ParamTable::opt_real(const std::string& key) const {
  const toml::node* n = lookup(key);
  if (!n) return std::nullopt;
  if (auto f = n->as_floating_point()) return f->get();
  if (auto i = n->as_integer()) return double(i->get());
  fail(key, std::string("expected a number, got ") + toml_type_name(*n));
}

bool ParamTable::has(const std::string& key) const {
  ctx_->known[tbl_].insert(key);
  note_key(qualified(key), false);
  return tbl_->contains(key);
}

std::optional<double> ParamTable::opt_double(const std::string& key) const {
  const auto v = opt_real(key);
  if (v && !std::isfinite(*v)) fail(key, "must be finite");
  return v;
}

double ParamTable::get_double(const std::string& key, double def) const {
  return opt_double(key).value_or(def);
}

std::optional<long long> ParamTable::opt_int(const std::string& key) const {
  const toml::node* n = lookup(key);
  if (!n) return std::nullopt;
  if (auto i = n->as_integer()) return i->get();
  fail(key, std::string("expected an integer, got ") + toml_type_name(*n));
}

long long ParamTable::get_int(const std::string& key, long long def) const {
  return opt_int(key).value_or(def);
}

std::optional<long long> ParamTable::opt_int_in(const std::string& key, long long lo, long long hi) const {
  const auto v = opt_int(key);
  if (v && (*v < lo || *v > hi))
    fail(key, "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + std::to_string(*v));
  return v;
}

long long ParamTable::get_int_in(const std::string& key, long long def, long long lo, long long hi) const {
  return opt_int_in(key, lo, hi).value_or(def);
}

std::string message_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::optional<double> ParamTable::opt_double_in(const std::string& key, double lo, double hi,
                                                const std::string& unit) const {
  const auto v = opt_double(key);
  if (v && !(*v >= lo && *v <= hi))
    fail(key, "must be in [" + message_number(lo) + ", " + message_number(hi) + "]" + (unit.empty() ? "" : " " + unit) + ", got " + message_number(*v));
  return v;
}

double ParamTable::get_double_in(const std::string& key, double def, double lo, double hi,
                                 const std::string& unit) const {
  return opt_double_in(key, lo, hi, unit).value_or(def);
}

bool ParamTable::get_bool(const std::string& key, bool def) const {
  const toml::node* n = lookup(key);
  if (!n) return def;
  if (auto b = n->as_boolean()) return b->get();
  fail(key, std::string("expected true or false, got ") + toml_type_name(*n));
}

std::optional<std::string> ParamTable::opt_string(const std::string& key) const {
  const toml::node* n = lookup(key);
  if (!n) return std::nullopt;
  if (auto s = n->as_string()) return s->get();
  fail(key, std::string("expected a string, got ") + toml_type_name(*n));
}

std::string ParamTable::get_string(const std::string& key, const std::string& def) const {
  return opt_string(key).value_or(def);
}

std::string ParamTable::get_choice(const std::string& key, const std::string& def,
                                   const std::vector<std::string>& choices) const {
  const std::string v = get_string(key, def);
  if (std::find(choices.begin(), choices.end(), v) == choices.end()) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "'" : ", '") + c + "'";
    fail(key, "'" + v + "' is not one of " + list);
  }
  return v;
}

std::optional<std::vector<double>> ParamTable::opt_doubles(const std::string& key,
                                                           std::size_t size) const {
  const toml::node* n = lookup(key);
  if (!n) return std::nullopt;
  const toml::array* a = n->as_array();
  if (!a) fail(key, std::string("expected an array of numbers, got ") + toml_type_name(*n));
  std::vector<double> out;
  for (const toml::node& e : *a) {
    if (auto f = e.as_floating_point()) out.push_back(f->get());
    else if (auto i = e.as_integer()) out.push_back(double(i->get()));
    else fail(key, std::string("array element is ") + toml_type_name(e) + ", expected a number");
    if (!std::isfinite(out.back())) fail(key, "array elements must be finite");
  }
  if (size > 0 && out.size() != size)
    fail(key, "expected " + std::to_string(size) + " numbers, got " + std::to_string(out.size()));
  return out;
}

std::optional<std::vector<std::pair<double, double>>> ParamTable::opt_pairs(const std::string& key) const {
  const toml::node* n = lookup(key);
  if (!n) return std::nullopt;
  const toml::array* a = n->as_array();
  if (!a) fail(key, std::string("expected an array of [a, b] pairs, got ") + toml_type_name(*n));
  std::vector<std::pair<double, double>> out;
  for (const toml::node& e : *a) {
    const toml::array* pr = e.as_array();
    if (!pr || pr->size() != 2) fail(key, "every element must be a pair [a, b] of numbers");
    double v[2];
    for (int i = 0; i < 2; ++i) {
      const toml::node& x = *pr->get(std::size_t(i));
      if (auto f = x.as_floating_point()) v[i] = f->get();
      else if (auto k = x.as_integer()) v[i] = double(k->get());
      else fail(key, std::string("pair element is ") + toml_type_name(x) + ", expected a number");
      if (!std::isfinite(v[i])) fail(key, "pair elements must be finite");
    }
    out.emplace_back(v[0], v[1]);
  }
  return out;
}

std::optional<std::vector<std::string>> ParamTable::opt_strings(const std::string& key) const {
  const toml::node* n = lookup(key);
  if (!n) return std::nullopt;
  const toml::array* a = n->as_array();
  if (!a) fail(key, std::string("expected an array of strings, got ") + toml_type_name(*n));
  std::vector<std::string> out;
  for (const toml::node& e : *a) {
    if (auto s = e.as_string()) out.push_back(s->get());
    else fail(key, std::string("array element is ") + toml_type_name(e) + ", expected a string");
  }
  return out;
}

const toml::array* ParamTable::opt_array(const std::string& key) const {
  const toml::node* n = lookup(key);
  if (!n) return nullptr;
  const toml::array* a = n->as_array();
  if (!a) fail(key, std::string("expected an array, got ") + toml_type_name(*n));
  return a;
}

bool ParamTable::has_table(const std::string& key) const {
  ctx_->known[tbl_].insert(key);
  note_key(qualified(key), true);
  const toml::node* n = tbl_->get(key);
  return n && n->is_table();
}

ParamTable ParamTable::sub(const std::string& key) const {
  note_key(qualified(key), true);
  const toml::node* n = lookup(key);
  if (!n) return ParamTable(&empty_, qualified(key), ctx_);
  if (!n->is_table()) fail(key, std::string("expected a table, got ") + toml_type_name(*n));
  return ParamTable(n->as_table(), qualified(key), ctx_);
}

std::vector<ParamTable> ParamTable::tables(const std::string& key) const {
  note_key(qualified(key), true);
  const toml::node* n = lookup(key);
  std::vector<ParamTable> out;
  if (!n) return out;
  const toml::array* a = n->as_array();
  if (!a) fail(key, std::string("expected an array of tables ([[") + key + "]]), got " + toml_type_name(*n));
  std::size_t i = 0;
  for (const toml::node& e : *a) {
    if (!e.is_table()) fail(key, "every element must be a table");
    ctx_->used.insert(&e);
    out.push_back(ParamTable(e.as_table(), qualified(key) + "[" + std::to_string(i++) + "]", ctx_));
  }
  return out;
}

void ParamTable::check_table(const toml::table& t, const std::string& path) const {
  for (auto&& [k, v] : t) {
    const std::string key(k.str());
    const std::string q = path.empty() ? key : path + "." + key;
    if (!ctx_->used.count(&v)) {
      std::ostringstream os;
      const auto it = ctx_->known.find(&t);
      const bool asked = it != ctx_->known.end() && it->second.count(key);
      if (path.empty() && !asked && ctx_->optional_sections.count(&v)) continue;  // a sensor section it does not read
      std::string best;
      std::size_t best_d = 4;  // suggest keys within edit distance 3
      // A misspelt override of a key the file has: suggest that key too.
      const bool overridden = ctx_->origins.count(&v) > 0;
      auto consider = [&](const std::string& cand) {
        if (const std::size_t d = edit_distance(key, cand); d < best_d && (overridden || !t.contains(cand)))
          best_d = d, best = cand;
      };
      if (it != ctx_->known.end())
        for (const auto& cand : it->second) consider(cand);
      if (path.empty() && (v.is_table() || v.is_array_of_tables()) && !asked) {  // a whole section ([[star]] too)
        os << origin_of(v, k.source().begin.line) << ": section [" << key << "]: ";
        if (std::find(ctx_->sections.begin(), ctx_->sections.end(), key) != ctx_->sections.end()) {
          os << "not read by " << ctx_->driver << " (remove it, or run the command that uses it)";
        } else {
          for (const auto& cand : ctx_->sections) consider(cand);
          os << "unknown section";
          if (!best.empty()) os << " (did you mean [" << best << "]?)";
        }
        throw InputError(os.str());
      }
      os << origin_of(v, k.source().begin.line) << ": key '" << q << "': unknown key";
      if (!best.empty()) os << " (did you mean '" << best << "'?)";
      else if (it == ctx_->known.end() || it->second.empty()) os << " (this table takes no parameters here)";
      throw InputError(os.str());
    }
    if (const toml::table* st = v.as_table()) check_table(*st, q);
    if (const toml::array* a = v.as_array()) {
      std::size_t i = 0;
      for (const toml::node& e : *a)
        if (const toml::table* et = e.as_table()) check_table(*et, q + "[" + std::to_string(i++) + "]");
    }
  }
}

void ParamTable::check_unused() const { check_table(*tbl_, path_); }

void ParamTable::skip(const std::string& key) const {
  const toml::node* n = lookup(key);
  if (!n) return;
  std::vector<const toml::node*> todo{n};
  while (!todo.empty()) {
    const toml::node* x = todo.back();
    todo.pop_back();
    ctx_->used.insert(x);
    if (const toml::table* t = x->as_table())
      for (auto&& [k, v] : *t) todo.push_back(&v);
    if (const toml::array* a = x->as_array())
      for (const toml::node& e : *a) todo.push_back(&e);
  }
}

}  // namespace starsim::scene
