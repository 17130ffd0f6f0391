#pragma once

// A parameter of a core module's config, declared once: a node reads it as a
// private parameter (snake_case) and offline_model as an option (the same
// name in kebab-case). Defaults are the config's own values.

#include <string>
#include <variant>

namespace hull_modelling {
namespace conversions {

struct CoreParameter {
  std::string name;  ///< snake_case
  std::variant<int*, float*, double*, bool*, std::string*> field;
  std::string help;

  /// "--name-in-kebab-case".
  std::string option() const {
    std::string o = "--" + name;
    for (char& c : o) c = c == '_' ? '-' : c;
    return o;
  }
};

}  // namespace conversions
}  // namespace hull_modelling
