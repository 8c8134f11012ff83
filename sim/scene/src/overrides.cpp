#include "starsim/scene/overrides.h"

#include <cctype>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/io/frames.h"
#include "starsim/scene/param_table.h"

namespace starsim::scene {
namespace {

struct Segment {
  std::string name;
  bool select = false;      // [..] given
  bool by_index = false;    // [i]
  std::size_t index = 0;
  std::string field, value; // [field=value]
};

bool valid_bare(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

std::vector<Segment> parse_path(const Override& o) {
  auto bad = [&](const std::string& why) -> void { throw InputError(o.origin() + ": " + why); };
  std::vector<Segment> out;
  std::size_t i = 0;
  const std::string& k = o.key;
  while (i <= k.size()) {
    Segment s;
    const std::size_t stop = k.find_first_of(".[", i);
    s.name = k.substr(i, stop == std::string::npos ? std::string::npos : stop - i);
    if (!valid_bare(s.name)) bad("'" + s.name + "' is not a key name (letters, digits, '_', '-')");
    i = stop == std::string::npos ? k.size() : stop;
    if (i < k.size() && k[i] == '[') {
      const std::size_t close = k.find(']', i);
      if (close == std::string::npos) bad("'[' without ']'");
      const std::string sel = k.substr(i + 1, close - i - 1);
      s.select = true;
      const std::size_t eq = sel.find('=');
      if (eq == std::string::npos) {
        if (sel.empty() || sel.find_first_not_of("0123456789") != std::string::npos || sel.size() > 9)
          bad("selector [" + sel + "] is neither an index [i] nor [key=value]");
        s.by_index = true;
        s.index = std::stoul(sel);
      } else {
        s.field = sel.substr(0, eq);
        s.value = sel.substr(eq + 1);
        if (!valid_bare(s.field)) bad("selector [" + sel + "]: '" + s.field + "' is not a key name");
        if (s.value.size() >= 2 && s.value.front() == '"' && s.value.back() == '"')
          s.value = s.value.substr(1, s.value.size() - 2);
      }
      i = close + 1;
    }
    out.push_back(s);
    if (i >= k.size()) break;
    if (k[i] != '.') bad("expected '.' after ']'");
    ++i;
    if (i == k.size()) bad("the key ends with '.'");
  }
  if (out.back().select) bad("a value needs a key after the selector [" + (out.back().by_index ? std::to_string(out.back().index) : out.back().field + "=" + out.back().value) + "]");
  return out;
}

// The value as TOML ("1.5", "true", "[1, 2]", "\"x\""), else as a string.
toml::table parse_value(const Override& o) {
  try {
    toml::table t = toml::parse("v = " + o.value, o.origin());
    if (t.size() == 1 && t.contains("v")) return t;
  } catch (const toml::parse_error&) {
    // An integer literal TOML cannot hold is an error, not the string "9223372036854775808".
    const std::string& v = o.value;
    const std::size_t d = (!v.empty() && (v[0] == '-' || v[0] == '+')) ? 1 : 0;
    if (v.size() > d && v.find_first_not_of("0123456789", d) == std::string::npos)
      throw InputError(o.origin() + ": key '" + o.key + "': " + v +
                       " is outside the 64-bit integer range -9223372036854775808..9223372036854775807");
  }
  toml::table t;
  t.insert("v", o.value);
  return t;
}

// Does the element's `field` equal `value` (strings as text, numbers by value)?
bool matches(const toml::table& t, const std::string& field, const std::string& value) {
  const toml::node* n = t.get(field);
  if (!n) return false;
  if (auto s = n->as_string()) return s->get() == value;
  if (n->is_number()) {
    try {
      std::size_t used = 0;
      const double v = std::stod(value, &used);
      return used == value.size() && n->value<double>() == v;
    } catch (...) {
      return false;
    }
  }
  if (auto b = n->as_boolean()) return (value == "true" && b->get()) || (value == "false" && !b->get());
  return false;
}

}  // namespace

Override parse_override(const std::string& arg) {
  const std::size_t eq = arg.find('=');
  // The key may itself hold '=' inside a selector: split at the first '=' outside [].
  std::size_t split = std::string::npos;
  int depth = 0;
  for (std::size_t i = 0; i < arg.size(); ++i) {
    if (arg[i] == '[') ++depth;
    else if (arg[i] == ']') --depth;
    else if (arg[i] == '=' && depth == 0) {
      split = i;
      break;
    }
  }
  if (eq == std::string::npos || split == std::string::npos || split == 0)
    throw InputError("--set '" + arg + "': expected KEY=VALUE, e.g. --set psf.sigma_px=1.2");
  return {arg.substr(0, split), arg.substr(split + 1)};
}

Override parse_unset(const std::string& key) {
  Override o{key, "", true};
  parse_path(o);  // InputError on a malformed key
  return o;
}

namespace {
// Forgets `n` and every node under it (a replaced or removed subtree).
void forget_tree(Origins& origins, const toml::node& n) {
  origins.erase(&n);
  if (const toml::table* t = n.as_table())
    for (auto&& [k, v] : *t) forget_tree(origins, v);
  if (const toml::array* a = n.as_array())
    for (const toml::node& e : *a) forget_tree(origins, e);
}
}  // namespace

Origins apply_overrides(toml::table& doc, const std::vector<Override>& overrides) {
  Origins origins;
  apply_overrides(doc, overrides, origins);
  return origins;
}

void apply_overrides(toml::table& doc, const std::vector<Override>& overrides, Origins& origins) {
  for (const Override& o : overrides) {
    const std::vector<Segment> path = parse_path(o);
    toml::table* t = &doc;
    std::string where;  // dotted path so far, for messages
    for (std::size_t s = 0; s + 1 < path.size(); ++s) {
      const Segment& seg = path[s];
      where += (where.empty() ? "" : ".") + seg.name;
      toml::node* n = t->get(seg.name);
      if (!seg.select) {
        if (!n && o.unset) throw InputError(o.origin() + ": the scenario has no table '" + where + "'");
        if (!n) {
          t->insert(seg.name, toml::table{});
          n = t->get(seg.name);
          origins[n] = o.origin();
        }
        if (!n->is_table())
          throw InputError(o.origin() + ": '" + where + "' is " + toml_type_name(*n) + ", not a table");
        t = n->as_table();
        continue;
      }
      toml::array* a = n ? n->as_array() : nullptr;
      if (!a || !a->is_array_of_tables() || a->empty())
        throw InputError(o.origin() + ": the scenario has no [[" + where + "]] tables to select from");
      toml::table* pick = nullptr;
      if (seg.by_index) {
        if (seg.index >= a->size())
          throw InputError(o.origin() + ": [[" + where + "]] has " + std::to_string(a->size()) +
                           " table(s); indices are 0.." + std::to_string(a->size() - 1));
        pick = a->get(seg.index)->as_table();
      } else {
        std::string seen;
        for (toml::node& e : *a) {
          toml::table* et = e.as_table();
          if (matches(*et, seg.field, seg.value)) {
            if (pick)
              throw InputError(o.origin() + ": more than one [[" + where + "]] has " + seg.field + " = " + seg.value);
            pick = et;
          }
          if (const toml::node* f = et->get(seg.field)) {
            std::ostringstream os;
            f->visit([&](const auto& v) { os << v; });
            seen += (seen.empty() ? "" : ", ") + os.str();
          }
        }
        if (!pick)
          throw InputError(o.origin() + ": no [[" + where + "]] has " + seg.field + " = " + seg.value +
                           (seen.empty() ? " (none has that key)" : " (" + seg.field + ": " + seen + ")"));
      }
      where += '[';  // (appends: GCC 12 warns falsely on "[" + s)
      where += seg.by_index ? std::to_string(seg.index) : seg.field + "=" + seg.value;
      where += ']';
      t = pick;
    }
    const std::string& key = path.back().name;
    if (o.unset) {
      const toml::node* old = t->get(key);
      if (!old)
        throw InputError(o.origin() + ": the scenario sets no key '" + (where.empty() ? key : where + "." + key) +
                         "' to remove");
      forget_tree(origins, *old);
      t->erase(key);
      continue;
    }
    const toml::table value = parse_value(o);
    if (const toml::node* old = t->get(key)) forget_tree(origins, *old);  // about to be replaced
    t->insert_or_assign(key, *value.get("v"));
    origins[t->get(key)] = o.origin();
  }
}

std::string to_toml_text(const toml::table& doc, const std::string& header) {
  std::ostringstream os;
  os << "# " << (header.empty() ? "the scenario with the command line's --set overrides applied" : header) << "\n"
     << doc << "\n";
  return os.str();
}

const std::vector<KeyOption>& key_options() {
  static const std::string formats = "comma-separated subset of " + io::frame_writer_names(",");
  static const std::vector<KeyOption> options{
      {"render", "frames", "scene.frames", false, "number of frames"},
      {"render", "seed", "scene.seed", false, "random seed 0..2^63-1"},
      {"render", "format", "output.formats", true, formats.c_str()},
      {"starmap", "frames", "scene.frames", false, "number of frames"},
      {"starmap", "seed", "scene.seed", false, "random seed 0..2^63-1"},
      {"starmap", "format", "output.formats", true, formats.c_str()},
      {"attitude", "attitudes", "montecarlo.attitudes", false, "random attitudes"},
      {"attitude", "seed", "scene.seed", false, "random seed 0..2^63-1"},
  };
  return options;
}

Override key_option_override(const KeyOption& o, const std::string& value, const std::string& label) {
  Override r;
  r.key = o.key;
  r.label = label;
  if (!o.list) {
    r.value = value;
    return r;
  }
  // "a,b" -> ["a", "b"]
  std::string a = "[";
  std::size_t b = 0;
  while (true) {
    const std::size_t e = value.find(',', b);
    const std::string item = value.substr(b, e == std::string::npos ? std::string::npos : e - b);
    if (item.empty())
      throw InputError(label + ": '" + value + "' has an empty entry; give e.g. exr,fits");
    a += (a.size() > 1 ? ", \"" : "\"");
    for (char c : item) {
      if (c == '"' || c == '\\') a += '\\';
      a += c;
    }
    a += '"';
    if (e == std::string::npos) break;
    b = e + 1;
  }
  r.value = a + "]";
  return r;
}

}  // namespace starsim::scene
