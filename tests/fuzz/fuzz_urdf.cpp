// The URDF loader (robot/): Model (6 joints) or Model7 from XML text, as load_any() picks the size.
//
// Input: "tool_link=NAME" and a newline, optionally, then the URDF's XML (without it the tool link is
// "tool").
// Properties: a bad URDF fails with ModelError alone (one line naming the source), never another
// exception; a loaded model has finite geometry and inertias, unit axes, lower < upper, efforts and speeds
// >= 0 (+inf: unbounded), positive masses, and finite kinematics, Jacobian and mass matrix at q = 0.
#include <cmath>
#include <string>

#include "fuzz_input.hpp"
#include "hdrac/robot/model.hpp"

namespace {

template <class M>
bool finite(const M& m) {
  return m.allFinite();
}

template <int N>
void check(const hdrac::robot::ModelN<N>& m) {
  using namespace hdrac::robot;
  for (int i = 0; i < N; ++i) {
    const Joint& j = m.joints[size_t(i)];
    FUZZ_CHECK(finite(j.origin.R) && finite(j.origin.p) && finite(j.axis) && finite(j.align));
    FUZZ_CHECK(std::abs(j.axis.norm() - 1) < 1e-6);
    FUZZ_CHECK(j.lower < j.upper);
    FUZZ_CHECK(j.effort >= 0 && j.velocity >= 0);  // +inf: no bound (a continuous joint without <limit>)
    const Link& l = m.links[size_t(i)];
    FUZZ_CHECK(std::isfinite(l.mass) && l.mass > 0);
    FUZZ_CHECK(finite(l.com) && finite(l.inertia));
  }
  FUZZ_CHECK(finite(m.tool.R) && finite(m.tool.p));
  FUZZ_CHECK(m.wrist_frame >= 0 && m.wrist_frame < N);
  const VecOf<N> q = VecOf<N>::Zero();
  KinematicsN<N> k;
  forward_kinematics(m, q, k);
  FUZZ_CHECK(finite(k.tool.R) && finite(k.tool.p) && finite(k.wrist_center));
  JacobianOf<N> J;
  tool_jacobian(m, k, J);
  FUZZ_CHECK(finite(J));
  FUZZ_CHECK(finite(mass_matrix(m, q)));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string xml(reinterpret_cast<const char*>(data), size);
  std::string tool = "tool";
  static const std::string kTool = "tool_link=";
  if (xml.compare(0, kTool.size(), kTool) == 0) {
    const size_t eol = xml.find('\n');
    tool = xml.substr(kTool.size(), eol == std::string::npos ? std::string::npos : eol - kTool.size());
    xml = eol == std::string::npos ? std::string() : xml.substr(eol + 1);
  }
  try {
    const hdrac::robot::AnyModel m = hdrac::robot::any_from_urdf_string(xml, "fuzz.urdf", tool);
    std::visit([](const auto& model) { check(model); }, m);
  } catch (const hdrac::robot::ModelError&) {
  }
  return 0;
}
