// Procedural textures of the scene format (scene.hpp TextureLayer): value noise, fBm, checker,
// bricks and wood stripes, evaluated on 2-D surface coordinates in metres. Everything here is a
// pure function of its arguments (seeded integer hashing, no global state), so the same inputs
// give bit-identical outputs on every thread and every run.
#pragma once

#include <cstdint>

#include "soi/common/scene/scene.hpp"

namespace soi::sim {

// Hash of an integer lattice point to [0, 1).
double LatticeValue(std::int64_t x, std::int64_t y, std::uint32_t seed);
// Value noise in [0, 1]: lattice values at unit spacing, quintic interpolation (C2).
double ValueNoise(double x, double y, std::uint32_t seed);
// Fractal sum of `octaves` value-noise octaves, normalised to [0, 1].
double Fbm(double x, double y, std::uint32_t seed, int octaves, double lacunarity, double gain);
// The same, band-limited to a footprint of `footprint` noise units (what one pixel covers):
// octaves whose cells are smaller than the footprint are replaced by their mean (0.5), those
// within a factor 2 of it fade out. footprint = 0 is Fbm itself. This is the renderer's texture
// antialiasing: sub-pixel detail would only alias, and skipping it is what keeps frames fast.
double FilteredFbm(double x, double y, std::uint32_t seed, int octaves, double lacunarity,
                   double gain, double footprint);

// The mask of one layer at surface point (u, v) in metres: 1 where the layer's colour shows
// fully (the odd checker squares, mortar, dark wood rings), 0 where the colour below stays.
// `footprint` (metres, 0 = none) band-limits the noise layers as FilteredFbm does.
double LayerMask(const scene::TextureLayer& layer, double u, double v, double footprint = 0);

// Diffuse albedo (linear RGB) of a material at (u, v): its base colour with each layer blended
// over it in order, by weight * mask.
geom::Vec3d MaterialAlbedo(const scene::Material& material, double u, double v,
                           double footprint = 0);

}  // namespace soi::sim
