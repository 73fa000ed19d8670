#include "hdrac/plant/payload.hpp"

namespace hdrac::plant {
using robot::Mat3;
using robot::Vec3;
namespace {
// Inertia of a point mass m at offset d about the origin: m (|d|^2 E - d d^T).
Mat3 point_inertia(double m, const Vec3& d) { return m * (d.squaredNorm() * Mat3::Identity() - d * d.transpose()); }
}  // namespace

robot::Link with_point_mass(const robot::Link& link, const Vec3& p, double kg) {
  robot::Link l = link;
  const double M = l.mass + kg;
  const Vec3 c = (l.mass * l.com + kg * p) / M;
  l.inertia = l.inertia + point_inertia(l.mass, l.com - c) + point_inertia(kg, p - c);
  l.com = c;
  l.mass = M;
  return l;
}

template <int N>
robot::ModelN<N> with_payload(const robot::ModelN<N>& model, double kg) {
  robot::ModelN<N> m = model;
  if (kg > 0) m.links[N - 1] = with_point_mass(m.links[N - 1], m.tool.p, kg);
  return m;
}
template robot::ModelN<6> with_payload(const robot::ModelN<6>&, double);
template robot::ModelN<7> with_payload(const robot::ModelN<7>&, double);

}  // namespace hdrac::plant
