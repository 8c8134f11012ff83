#pragma once
// Errors shared by all modules.
//  - ParamError: a model parameter is out of range. `key` is the parameter's
//    name exactly as the scenario spells it, so the loader can add file/line.
//  - InputError: a fully formatted one-line message about user input
//    ("file:line: key 'k': reason"); the CLI prints it and exits with code 2.
//  - OutputError: writing a result failed (disk full, file-size limit, no
//    permission); "path: reason", naming the file it hit. The CLI exits 1:
//    the input was fine, the machine refused the output.
#include <stdexcept>
#include <string>

namespace starsim {

class ParamError : public std::invalid_argument {
 public:
  ParamError(std::string key, const std::string& reason)
      : std::invalid_argument(key + ": " + reason), key_(std::move(key)), reason_(reason) {}
  const std::string& key() const { return key_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string key_, reason_;
};

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws ParamError(key, reason) unless cond holds.
inline void require(bool cond, const char* key, const std::string& reason) {
  if (!cond) throw ParamError(key, reason);
}

}  // namespace starsim
