#include "sa_rl/envs/render_planes.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace sa_rl::envs {
namespace {

const RgbColor kBackground{24, 24, 32};
const RgbColor kGridLine{44, 44, 56};
// Colour-blind-safe-ish distinct hues (Okabe-Ito first, then a few more).
const RgbColor kChannelColors[] = {
    {230, 159, 0}, {86, 180, 233},  {0, 158, 115},   {240, 228, 66},  {0, 114, 178},
    {213, 94, 0},  {204, 121, 167}, {255, 255, 255}, {160, 160, 160}, {120, 220, 120}};

}  // namespace

std::vector<RgbColor> plane_palette(int channels) {
  std::vector<RgbColor> palette = {kBackground, kGridLine};
  for (int c = 0; c < channels; ++c) palette.push_back(kChannelColors[c % 10]);
  return palette;
}

RgbImage render_planes(const Eigen::VectorXd& obs, const ImageShape& shape, int cell_px) {
  if (!shape.is_image() || obs.size() != shape.channels * shape.height * shape.width) {
    throw std::invalid_argument("render_planes: observation of " + std::to_string(obs.size()) +
                                " values does not match the image shape");
  }
  if (cell_px < 2) throw std::invalid_argument("render_planes: cell_px must be >= 2");
  RgbImage image(shape.width * cell_px + 1, shape.height * cell_px + 1, kGridLine);
  const int plane = shape.height * shape.width;
  for (int y = 0; y < shape.height; ++y) {
    for (int x = 0; x < shape.width; ++x) {
      double r = kBackground.r, g = kBackground.g, b = kBackground.b;
      for (int c = 0; c < shape.channels; ++c) {
        const double v = std::clamp(obs(c * plane + y * shape.width + x), 0.0, 1.0);
        const RgbColor& k = kChannelColors[c % 10];
        r += v * (k.r - r);
        g += v * (k.g - g);
        b += v * (k.b - b);
      }
      const RgbColor color{static_cast<uint8_t>(r + 0.5), static_cast<uint8_t>(g + 0.5),
                           static_cast<uint8_t>(b + 0.5)};
      image.fill_rect(x * cell_px + 1, y * cell_px + 1, cell_px - 1, cell_px - 1, color);
    }
  }
  return image;
}

RgbImage side_by_side(const RgbImage& left, const RgbImage& right, int gap) {
  RgbImage out(left.width + gap + right.width, std::max(left.height, right.height), kBackground);
  out.paste(left, 0, 0);
  out.paste(right, left.width + gap, 0);
  return out;
}

}  // namespace sa_rl::envs
