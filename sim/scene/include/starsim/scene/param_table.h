#pragma once
// ParamTable: typed, range-checked access to one TOML table of a scenario,
// pbrt-v4 style: every key a model reads is marked used; check_unused() then
// reports any key nobody read (a misspelling) with its file and line, and
// suggests the nearest known key. All errors are starsim::InputError with a
// one-line message "FILE:LINE: key 'a.b': reason".
#include <toml++/toml.h>

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace starsim::scene {

struct Document;  // scenario.h

class ParamTable {
 public:
  // `file` is the name used in messages; `root` must outlive the ParamTable.
  // `origins` names the nodes set by --set overrides (overrides.h): messages
  // about them cite the override instead of FILE:LINE.
  ParamTable(const toml::table& root, std::string file, std::map<const toml::node*, std::string> origins = {});
  // A scenario document (scenario.h): its origins, and the sections its
  // sensor provided, which check_unused() lets a command leave unread.
  ParamTable(const Document& doc, std::string file);

  bool has(const std::string& key) const;

  double get_double(const std::string& key, double def) const;
  std::optional<double> opt_double(const std::string& key) const;
  // Any number, nan and inf included (data files, not physics parameters).
  std::optional<double> opt_real(const std::string& key) const;
  long long get_int(const std::string& key, long long def) const;
  std::optional<long long> opt_int(const std::string& key) const;
  // Integer checked against [lo, hi] before any narrowing (TOML integers are
  // 64-bit): "must be in lo..hi, got v".
  long long get_int_in(const std::string& key, long long def, long long lo, long long hi) const;
  std::optional<long long> opt_int_in(const std::string& key, long long lo, long long hi) const;
  // Number checked against [lo, hi] (finite): "must be in [lo, hi] UNIT, got v".
  double get_double_in(const std::string& key, double def, double lo, double hi, const std::string& unit = "") const;
  std::optional<double> opt_double_in(const std::string& key, double lo, double hi, const std::string& unit = "") const;
  bool get_bool(const std::string& key, bool def) const;
  std::string get_string(const std::string& key, const std::string& def) const;
  std::optional<std::string> opt_string(const std::string& key) const;
  // Numeric array (integers accepted); `size` > 0 requires exactly that length.
  std::optional<std::vector<double>> opt_doubles(const std::string& key, std::size_t size = 0) const;
  // Array of two-number arrays, e.g. [[400, 0.3], [500, 0.6]].
  std::optional<std::vector<std::pair<double, double>>> opt_pairs(const std::string& key) const;
  std::optional<std::vector<std::string>> opt_strings(const std::string& key) const;
  // Any array (elements unchecked); nullptr when absent.
  const toml::array* opt_array(const std::string& key) const;
  // String that must be one of `choices`.
  std::string get_choice(const std::string& key, const std::string& def,
                         const std::vector<std::string>& choices) const;

  // Sub-table (empty table if absent, so defaults apply).
  ParamTable sub(const std::string& key) const;
  bool has_table(const std::string& key) const;
  // Array of tables ([[key]] entries).
  std::vector<ParamTable> tables(const std::string& key) const;

  // Throws InputError about `key` in this table (line of the key if present,
  // else of the table).
  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;
  // Full dotted name of `key` in this table, e.g. "detector.read_noise_e".
  std::string qualified(const std::string& key) const;
  const std::string& file() const { return ctx_->file; }
  // The TOML table itself (read-only; reading it marks nothing used).
  const toml::table& table() const { return *tbl_; }
  // "FILE:LINE" of this table, or of `key` in it when present.
  std::string where(const std::string& key = "") const;

  // Reports the first key in the whole document that no one read. A whole
  // top-level table nobody asked for is reported as a section the driver
  // (set_driver) does not read.
  void check_unused() const;
  // Marks `key` and everything under it as read: a section another command
  // reads and this one tolerates (starsim sweep on a file with [regress]).
  void skip(const std::string& key) const;
  // The command reading this document ("starsim microstep") and every section
  // name any command reads, so that check_unused() can tell "not read by this
  // command" from "unknown section".
  void set_driver(std::string name, std::vector<std::string> all_sections) const {
    ctx_->driver = std::move(name);
    ctx_->sections = std::move(all_sections);
  }

 private:
  struct Context {
    std::string file;
    std::string driver = "this command";
    std::map<const toml::node*, std::string> origins;
    std::set<const toml::node*> optional_sections;
    std::vector<std::string> sections;
    std::set<const toml::node*> used;
    std::map<const toml::table*, std::set<std::string>> known;  // keys asked for, per table
  };
  ParamTable(const toml::table* t, std::string path, std::shared_ptr<Context> ctx)
      : tbl_(t), path_(std::move(path)), ctx_(std::move(ctx)) {}
  const toml::node* lookup(const std::string& key) const;  // marks used
  // "FILE:LINE" of a node, or the override that set it.
  std::string origin_of(const toml::node& n, std::size_t line) const;
  void check_table(const toml::table& t, const std::string& path) const;

  const toml::table* tbl_;
  std::string path_;
  std::shared_ptr<Context> ctx_;
  static const toml::table empty_;
};

// "a number", "a table", ... for messages about a value's type.
const char* toml_type_name(const toml::node& n);
// A number as messages show it (ostream default: 0.8, 1e+300).
std::string message_number(double v);

// Parses TOML text; syntax errors become InputError "FILE:LINE: reason".
// The key census, for the test that checks the key reference in README.md
// against the loaders (tests/sim/test_key_reference.cpp): while a census is
// open, every key any ParamTable is asked for is recorded as a dotted path
// without array indices ("microstep.run.name"), tables apart from values.
struct KeyCensus {
  std::set<std::string> values;  // keys read as values (or asked whether present)
  std::set<std::string> tables;  // keys read as tables or arrays of tables
};
// Opens (`c`) or closes (nullptr) the census; not thread-safe (tests only).
void set_key_census(KeyCensus* c);

toml::table parse_toml(const std::string& text, const std::string& file);

}  // namespace starsim::scene
