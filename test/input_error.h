#pragma once

// The message of the InputError a call throws: tests compare what users would read.

#include <functional>
#include <string>

#include "sa_rl/common/error.h"

namespace sa_rl::test {

// "" if `f` throws no InputError (any other exception propagates and fails the test).
inline std::string input_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace sa_rl::test
