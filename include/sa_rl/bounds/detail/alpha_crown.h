#pragma once

// alpha-CROWN (bounds.h's Method::kAlphaCrown), internal to src/bounds: CROWN's relaxed lines
// made free parameters and optimized by Adam per bounded quantity, in chunks of the batch.

#include "sa_rl/bounds/bounds.h"

namespace sa_rl::bounds::detail {

// The result as constants on `tape` (alpha-CROWN records tapes of its own per iteration).
// head_as_identity: the network's last activation is left out (monotone_head_bounds).
template <typename T>
OutputBounds<T> alpha_crown_in_chunks(Tape<T>& tape, const nn::BasicNetwork<T>& net,
                                      const InputBox<T>& box, const Specification<T>* spec,
                                      const AlphaCrownOptions& options, bool head_as_identity);

}  // namespace sa_rl::bounds::detail
