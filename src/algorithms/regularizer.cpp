#include "sa_rl/algorithms/regularizer.h"

#include <string>

namespace sa_rl::algorithms {

const char* regularizer_name(Regularizer r) {
  switch (r) {
    case Regularizer::kSgld:
      return "sgld";
    case Regularizer::kConvex:
      return "convex";
    case Regularizer::kPgd:
      return "pgd";
    default:
      return "none";
  }
}

Regularizer read_regularizer(const ConfigNode& v, std::initializer_list<Regularizer> allowed) {
  const std::string name = v.as_string();
  std::string names = "none";
  size_t i = 0;
  if (name == "none") return Regularizer::kNone;
  for (Regularizer r : allowed) {
    if (name == regularizer_name(r)) return r;
    names += ++i == allowed.size() ? " or " : ", ";
    names += regularizer_name(r);
  }
  v.fail("expected " + names + ", got " + v.repr());
}

}  // namespace sa_rl::algorithms
