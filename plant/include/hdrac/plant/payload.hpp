// plant.mismatch.payload: a point mass at the tool point merged into the last link by the parallel-axis
// theorem, the same arithmetic for every engine.
#pragma once

#include <hdrac/robot/model.hpp>

namespace hdrac::plant {

// The link with a point mass of `kg` at `p` (in the link's frame) added: its mass, centre of mass and the
// inertia about the new centre.
robot::Link with_point_mass(const robot::Link& link, const robot::Vec3& p, double kg);

// The model with `kg` at its tool point merged into its last link (the model itself for kg = 0).
template <int N>
robot::ModelN<N> with_payload(const robot::ModelN<N>& model, double kg);

}  // namespace hdrac::plant
