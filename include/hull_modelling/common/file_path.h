#pragma once

// Small helpers on file paths.

#include <string>

namespace hull_modelling {
namespace common {

/// Lower-case extension of a path including the dot ("" when there is none).
std::string fileExtension(const std::string& path);

/// The folder part of a path: "." for a bare name, "/" for a file in the root.
std::string parentFolder(const std::string& path);

}  // namespace common
}  // namespace hull_modelling
