#pragma once

#include <stdexcept>
#include <string>

namespace hull_modelling {
namespace common {

/// Base of the errors thrown by the core: the message names what was wrong.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file could not be opened, read, written or renamed.
class IoError : public Error {
 public:
  using Error::Error;
};

/// Input (a file or a message) does not follow its format.
class FormatError : public Error {
 public:
  using Error::Error;
};

}  // namespace common
}  // namespace hull_modelling
