// The "machine" member of the report: what the figures were measured on.
#include <sys/utsname.h>
#include <unistd.h>

#include <Eigen/Core>
#include <ctime>
#include <fstream>
#include <kdl/config.h>
#include <lcm/lcm_version.h>
#include <sstream>
#include <string>

#include "bench.hpp"

namespace hdrac::bench {

namespace {
std::string first_field(const char* path, const std::string& key) {
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) {
      const size_t c = line.find_first_of(":=");
      if (c == std::string::npos) return "";
      size_t b = c + 1;
      while (b < line.size() && line[b] == ' ') ++b;
      std::string v = line.substr(b);
      if (v.size() >= 2 && v.front() == '"' && v.back() == '"') v = v.substr(1, v.size() - 2);
      return v;
    }
  return "";
}
std::string file_line(const char* path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  return line;
}
}  // namespace

void write_machine(Json& j) {
  j.begin_object("machine");
  j.kv("cpu_model", first_field("/proc/cpuinfo", "model name"));
  j.kv("online_cpus", int64_t(sysconf(_SC_NPROCESSORS_ONLN)));
  j.kv("hypervisor", first_field("/proc/cpuinfo", "flags").find("hypervisor") != std::string::npos);
  utsname u;
  if (uname(&u) == 0) {
    j.kv("kernel", std::string(u.sysname) + " " + u.release + " " + u.version);
    j.kv("arch", u.machine);
  }
  j.kv("preempt_rt", file_line("/sys/kernel/realtime") == "1");
  j.kv("mem_total", first_field("/proc/meminfo", "MemTotal"));
  j.kv("loadavg_at_start", file_line("/proc/loadavg"));
  j.kv("os", first_field("/etc/os-release", "PRETTY_NAME"));
  j.kv("compiler", std::string("gcc ") + __VERSION__);
#ifdef HDRAC_BENCH_BUILD_TYPE
  j.kv("build_type", HDRAC_BENCH_BUILD_TYPE);
#endif
  {
    std::ostringstream s;
    s << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION;
    j.kv("eigen", s.str());
  }
  j.kv("orocos_kdl", KDL_VERSION_STRING);
  {
    std::ostringstream s;
    s << LCM_VERSION_MAJOR << "." << LCM_VERSION_MINOR << "." << LCM_VERSION_PATCH;
    j.kv("lcm", s.str());
  }
  char when[64];
  const std::time_t t = std::time(nullptr);
  std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  j.kv("date_utc", when);
  j.end_object();
}

}  // namespace hdrac::bench
