#pragma once

// The SA regularizers, one vocabulary for every algorithm's config (each accepts its subset):
// SGLD (a search in B(s): a lower bound), convex relaxation (an upper bound), PGD (SA-DQN's
// search of the greedy margin).

#include <initializer_list>

#include "sa_rl/common/config.h"

namespace sa_rl::algorithms {

enum class Regularizer { kNone, kSgld, kConvex, kPgd };
const char* regularizer_name(Regularizer r);  // "none", "sgld", "convex", "pgd"

// The config value `v` among none and `allowed`; fails naming them otherwise.
Regularizer read_regularizer(const ConfigNode& v, std::initializer_list<Regularizer> allowed);

}  // namespace sa_rl::algorithms
