#pragma once

#include <stdexcept>
#include <string>

namespace sa_rl {

// Invalid user input (config file, CLI argument, network file). Tools map it to exit code 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sa_rl
