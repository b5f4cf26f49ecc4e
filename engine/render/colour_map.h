// Colour maps for scalar fields: value in [0, 1] -> RGB in [0, 1].
#pragma once

#include <string>

namespace magbrush {

struct Rgb {
  double r = 0, g = 0, b = 0;
};

enum class ColourMap {
  kViridis,  // perceptually uniform, colour-blind safe (matplotlib's default); the default here
  kRainbow,  // blue-cyan-green-yellow-red, as FEM packages draw flux density maps
  kGrey,     // black to white
};

// Colour at t (clamped to [0, 1]; NaN gives mid grey). Piecewise linear between anchors.
Rgb colour_at(ColourMap map, double t);

// "viridis", "rainbow", "grey"; throws Error(kInvalidInput) for another name.
ColourMap colour_map_from_name(const std::string& name);

}  // namespace magbrush
