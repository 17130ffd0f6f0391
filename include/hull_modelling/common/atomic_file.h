#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace hull_modelling {
namespace common {

/// Writes a file so that a crash or a kill never leaves it half written: the
/// writer fills a temporary file in the same folder, which is flushed to disk and
/// then renamed over `path`. If the writer throws or any write fails, the
/// temporary file is removed, `path` keeps its old content, and IoError (or the
/// writer's exception) is thrown.
void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& writer,
                         bool binary = true);

}  // namespace common
}  // namespace hull_modelling
