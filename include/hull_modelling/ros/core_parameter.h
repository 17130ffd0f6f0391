#pragma once

// A parameter of a core module's config, declared once: a node reads it as a
// private parameter (snake_case) and offline_model as an option (the same
// name in kebab-case). Defaults are the config's own values.

#include <cstddef>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

namespace hull_modelling {
namespace conversions {

struct CoreParameter {
  std::string name;  ///< snake_case
  std::variant<int*, size_t*, float*, double*, bool*, std::string*> field;
  std::string help;

  /// "--name-in-kebab-case".
  std::string option() const {
    std::string o = "--" + name;
    for (char& c : o) c = c == '_' ? '-' : c;
    return o;
  }
};

/// Reads each parameter from `nh` (a ros::NodeHandle), the field's value its
/// default; counts (size_t) are read as integers and negative ones refused.
/// Throws std::invalid_argument naming a negative count.
template <typename NodeHandle>
void readParameters(const NodeHandle& nh, const std::vector<CoreParameter>& params) {
  for (const CoreParameter& p : params) {
    std::visit(
        [&](auto* field) {
          if constexpr (std::is_same_v<decltype(field), size_t*>) {
            int value = static_cast<int>(*field);
            nh.param(p.name, value, value);
            if (value < 0) throw std::invalid_argument(p.name + " must not be negative");
            *field = static_cast<size_t>(value);
          } else {
            nh.param(p.name, *field, *field);
          }
        },
        p.field);
  }
}

}  // namespace conversions
}  // namespace hull_modelling
