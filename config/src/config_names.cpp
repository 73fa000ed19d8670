#include <cstring>

#include "hdrac/config/config.hpp"

namespace hdrac {
namespace {

template <typename E, size_t N>
bool parse_name(const std::string& s, E& out, const char* const (&names)[N]) {
  for (size_t i = 0; i < N; ++i)
    if (s == names[i]) {
      out = static_cast<E>(i);
      return true;
    }
  return false;
}

const char* const kScheme[] = {"rac", "darac", "drrac", "hdrac"};
const char* const kVariant[] = {"dddlsm", "svd", "dlsm"};
const char* const kTask[] = {"position", "pose"};
const char* const kDamping[] = {"rho1", "rho2", "rho3", "rho4"};
const char* const kOrientation[] = {"theta", "tan_half", "sin", "sin_half"};
const char* const kLimits[] = {"ignore", "scale"};
const char* const kTrajectory[] = {"none", "line", "circle", "waypoints", "samples"};

}  // namespace

const char* to_string(Scheme v) { return kScheme[static_cast<int>(v)]; }
const char* to_string(Variant v) { return kVariant[static_cast<int>(v)]; }
const char* to_string(Task v) { return kTask[static_cast<int>(v)]; }
const char* to_string(Damping v) { return kDamping[static_cast<int>(v)]; }
const char* to_string(OrientationError v) { return kOrientation[static_cast<int>(v)]; }
const char* to_string(Limits v) { return kLimits[static_cast<int>(v)]; }
bool parse(const std::string& s, Scheme& v) { return parse_name(s, v, kScheme); }
bool parse(const std::string& s, Variant& v) { return parse_name(s, v, kVariant); }
bool parse(const std::string& s, Task& v) { return parse_name(s, v, kTask); }
bool parse(const std::string& s, Damping& v) { return parse_name(s, v, kDamping); }
bool parse(const std::string& s, OrientationError& v) { return parse_name(s, v, kOrientation); }
bool parse(const std::string& s, Limits& v) { return parse_name(s, v, kLimits); }
const char* to_string(TrajectoryKind v) { return kTrajectory[static_cast<int>(v)]; }
bool parse(const std::string& s, TrajectoryKind& v) { return parse_name(s, v, kTrajectory); }

}  // namespace hdrac
