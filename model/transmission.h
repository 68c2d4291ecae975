// Light through thin parts (ears, nostril wings, fingers): the transmission term of the shading
// model (model/shading_model.h, B).
//
// The visibility cache zeroes every light below a vertex's horizon, so an ear lit from behind
// stays dark although the path tracer's random walks carry that light through a few millimetres
// of tissue. For a vertex v with normal n_v, the thickness ray from just inside the surface along
// -n_v finds the back surface at distance t_v. Where t_v <= max_thickness the back point
// p_b = p_v - t_v n_v gets its own visibility over the hemisphere around -n_v (the back-visibility
// cache: a VisibilityCache whose normals are -n_v and whose rays start at p_b), and
//
//   B_v = sum_k Vb_k(v) (L_k Omega_k) max0(-n_v . w_k)       (RGB)
//
// is the irradiance on the back side. Thicker vertices have no back bits (B_v = 0): a body more
// than a couple of centimetres thick passes no light at skin's mean free paths. The equation
// scales B by a learned per-channel transmittance tau (the material net sees the thickness). A
// sample interpolates B barycentrically, like the visibility.
#pragma once

#include "core/asset.h"
#include "core/math.h"
#include "model/visibility.h"

#include <vector>

namespace lsf {

class RayScene;
struct LightSet;

inline constexpr float kTransmissionMaxThicknessMm = 20.0f;

// Normals -n_v; bits from the back point of each vertex thinner than max_thickness_m (all 0 for
// the others). `scene` must be built from `mesh`; candidates as the SkyDome's N.
VisibilityCache build_back_visibility_cache(const RayScene& scene, const Mesh& mesh, int candidates,
                                            float max_thickness_m = kTransmissionMaxThicknessMm *
                                                                    1e-3f);

// B_v for every vertex (0 where no back bit is set), accumulated in light order.
std::vector<Vec3f> back_irradiance(const VisibilityCache& back, const LightSet& lights);

// B at a sample: interpolate_vertex (core/asset.h), like every per-vertex input.

}  // namespace lsf
