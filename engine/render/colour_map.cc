#include "render/colour_map.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/error.h"

namespace magbrush {
namespace {
Rgb hex(unsigned v) {
  return {((v >> 16) & 0xff) / 255.0, ((v >> 8) & 0xff) / 255.0, (v & 0xff) / 255.0};
}

template <std::size_t N>
Rgb interpolate(const std::array<Rgb, N>& anchors, double t) {
  const double u = t * (N - 1);
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(u), N - 2);
  const double a = u - k;
  const Rgb& p = anchors[k];
  const Rgb& q = anchors[k + 1];
  return {p.r + a * (q.r - p.r), p.g + a * (q.g - p.g), p.b + a * (q.b - p.b)};
}
}  // namespace

Rgb colour_at(ColourMap map, double t) {
  if (std::isnan(t)) return {0.5, 0.5, 0.5};
  t = std::clamp(t, 0.0, 1.0);
  switch (map) {
    case ColourMap::kViridis: {
      // viridis sampled at t = 0, 0.1, ..., 1
      static const std::array<Rgb, 11> a = {
          hex(0x440154), hex(0x482475), hex(0x414487), hex(0x355f8d), hex(0x2a788e), hex(0x21918c),
          hex(0x22a884), hex(0x44bf70), hex(0x7ad151), hex(0xbddf26), hex(0xfde725)};
      return interpolate(a, t);
    }
    case ColourMap::kRainbow: {
      static const std::array<Rgb, 5> a = {Rgb{0, 0, 0.85}, Rgb{0, 0.8, 1}, Rgb{0.1, 0.85, 0.1},
                                           Rgb{1, 0.9, 0}, Rgb{0.85, 0, 0}};
      return interpolate(a, t);
    }
    case ColourMap::kGrey:
      return {t, t, t};
  }
  return {t, t, t};
}

ColourMap colour_map_from_name(const std::string& name) {
  if (name == "viridis") return ColourMap::kViridis;
  if (name == "rainbow") return ColourMap::kRainbow;
  if (name == "grey") return ColourMap::kGrey;
  throw Error(Code::kInvalidInput,
              "colour map '" + name + "' is not one of viridis, rainbow, grey");
}

}  // namespace magbrush
