#include "hull_modelling/common/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/file_path.h"

namespace hull_modelling {
namespace common {

namespace {

std::string errnoText() { return std::strerror(errno); }

}  // namespace

void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& writer,
                         bool binary) {
  if (path.empty()) throw IoError("cannot write a file with an empty name");
  std::string pattern = path + ".tmp-XXXXXX";
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw IoError(path + ": cannot create a temporary file: " + errnoText());
  ::close(fd);
  const std::string tmp(name.data());
  try {
    {
      std::ofstream out(tmp, binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
      if (!out) throw IoError(path + ": cannot open " + tmp + ": " + errnoText());
      writer(out);
      out.flush();
      if (!out) throw IoError(path + ": write failed: " + errnoText());
    }
    // Make the data durable before the rename makes it visible.
    const int sync_fd = ::open(tmp.c_str(), O_RDONLY);
    if (sync_fd >= 0) {
      ::fsync(sync_fd);
      ::close(sync_fd);
    }
    // mkstemp creates 0600; give the file the usual permissions.
    const mode_t mask = ::umask(0);
    ::umask(mask);
    ::chmod(tmp.c_str(), 0666 & ~mask);
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
      throw IoError(path + ": cannot rename the temporary file into place: " + errnoText());
    }
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  const int dir_fd = ::open(parentFolder(path).c_str(), O_RDONLY | O_DIRECTORY);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

}  // namespace common
}  // namespace hull_modelling
