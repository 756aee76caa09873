#pragma once

// Pictures of image observations (MinAtar's planes): each cell takes its channels' colours
// blended in channel order by their values, so a 0/1 observation shows its highest set channel
// (MinAtar's own display rule) and a perturbed observation shows its partial values as tints.

#include <Eigen/Core>
#include <vector>

#include "sa_rl/common/image.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::envs {

// The background and one colour per channel (distinct for up to 10 channels).
std::vector<RgbColor> plane_palette(int channels);

// `observation`: shape.channels * height * width values, channel-major. cell_px pixels per cell,
// with a one-pixel grid line. Throws std::invalid_argument on a size mismatch.
RgbImage render_planes(const Eigen::VectorXd& observation, const ImageShape& shape, int cell_px);

// Two pictures of one height side by side with a gap (e.g. the true state and what the
// attacked agent saw).
RgbImage side_by_side(const RgbImage& left, const RgbImage& right, int gap = 8);

}  // namespace sa_rl::envs
