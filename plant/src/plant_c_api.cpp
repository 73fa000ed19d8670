#include <cstring>
#include <memory>
#include <string>
#include <variant>

#include <hdrac/config/config_schema.hpp>

#include "hdrac/plant/payload.hpp"
#include "hdrac/plant/plant.hpp"
#include "hdrac/plant/plant_c.h"

using namespace hdrac;

struct hdrac_plant {
  robot::AnyModel model;  // PlantN keeps a reference: the struct never moves
  std::variant<std::unique_ptr<plant::PlantN<6>>, std::unique_ptr<plant::PlantN<7>>> plant;
  robot::AnyModel simulated;  // the model with the payload merged: what the engines simulate
  robot::Vec3 gravity;
};

namespace {

void message(char* err, int err_len, const std::string& what) {
  if (err && err_len > 0) {
    std::strncpy(err, what.c_str(), static_cast<size_t>(err_len) - 1);
    err[err_len - 1] = '\0';
  }
}

template <typename F>
int with(const hdrac_plant_t* p, F&& f) {
  if (!p) return HDRAC_PLANT_E_ARG;
  return std::visit([&](const auto& plant) { return f(*plant); }, p->plant);
}

hdrac_plant_t* open_plant(const char* urdf_path, const char* tool_link, const char* engine, const double gravity[3],
                          double period, double physics_step, const double* q0, const double* qd0, double ode_erp,
                          double payload, char* err, int err_len) {
  try {
    if (!(ode_erp >= 0 && ode_erp <= 1)) throw std::invalid_argument("ODE's ERP must be within 0..1");
    const Field* range = find_field("plant.mismatch.payload");
    if (!(payload >= range->lo && payload <= range->hi))
      throw std::invalid_argument("the payload must be within " + std::to_string(range->lo) + ".." +
                                  std::to_string(range->hi) + " kg (plant.mismatch.payload)");
    if (!urdf_path || !engine || !gravity || !q0 || !qd0) throw std::invalid_argument("a null argument");
    auto model = robot::load_any(urdf_path, tool_link ? tool_link : "tool");
    auto simulated = std::visit([&](const auto& m) { return robot::AnyModel(plant::with_payload(m, payload)); }, model);
    auto p = std::make_unique<hdrac_plant>(
        hdrac_plant{std::move(model), {}, std::move(simulated), robot::Vec3(gravity[0], gravity[1], gravity[2])});
    std::visit(
        [&](const auto& model) {
          constexpr int N = std::decay_t<decltype(model)>::dof;
          plant::PlantSetupN<N> s;
          s.payload = payload;
          s.gravity = robot::Vec3(gravity[0], gravity[1], gravity[2]);
          s.period = period;
          s.physics_step = physics_step;
          s.q0 = Eigen::Map<const robot::VecOf<N>>(q0);
          s.qd0 = Eigen::Map<const robot::VecOf<N>>(qd0);
          s.engine = engine;
          s.ode_erp = ode_erp;
          p->plant = std::make_unique<plant::PlantN<N>>(model, s);
        },
        p->model);
    return p.release();
  } catch (const std::exception& e) {
    message(err, err_len, e.what());
    return nullptr;
  }
}

}  // namespace

extern "C" {

hdrac_plant_t* hdrac_plant_open(const char* urdf_path, const char* tool_link, const char* engine,
                                const double gravity[3], double period, double physics_step, const double* q0,
                                const double* qd0, char* err, int err_len) {
  return open_plant(urdf_path, tool_link, engine, gravity, period, physics_step, q0, qd0, plant::WorldOptions{}.erp,
                    0.0, err, err_len);
}

hdrac_plant_t* hdrac_plant_open_payload(const char* urdf_path, const char* tool_link, const char* engine,
                                        const double gravity[3], double period, double physics_step, const double* q0,
                                        const double* qd0, double payload_kg, char* err, int err_len) {
  return open_plant(urdf_path, tool_link, engine, gravity, period, physics_step, q0, qd0, plant::WorldOptions{}.erp,
                    payload_kg, err, err_len);
}

hdrac_plant_t* hdrac_plant_open_ode_erp(const char* urdf_path, const char* tool_link, const double gravity[3],
                                        double period, double physics_step, const double* q0, const double* qd0,
                                        double ode_erp, char* err, int err_len) {
  return open_plant(urdf_path, tool_link, "ode", gravity, period, physics_step, q0, qd0, ode_erp, 0.0, err, err_len);
}

void hdrac_plant_free(hdrac_plant_t* p) { delete p; }

int hdrac_plant_dof(const hdrac_plant_t* p) {
  return with(p, [](const auto& plant) { return int(plant.q().size()); });
}

int hdrac_plant_step(hdrac_plant_t* p, const double* tau) {
  if (!tau) return HDRAC_PLANT_E_ARG;
  return with(p, [&](auto& plant) {
    using Vec = std::decay_t<decltype(plant.q())>;
    return plant.step_period(Eigen::Map<const Vec>(tau), false) ? HDRAC_PLANT_OK : HDRAC_PLANT_E_ENGINE;
  });
}

int hdrac_plant_state(const hdrac_plant_t* p, double* q, double* qd) {
  return with(p, [&](const auto& plant) {
    for (int i = 0; i < plant.q().size(); ++i) {
      if (q) q[i] = plant.q()[i];
      if (qd) qd[i] = plant.qd()[i];
    }
    return HDRAC_PLANT_OK;
  });
}

int hdrac_plant_engine(const hdrac_plant_t* p, char* out, int out_len) {
  if (!out || out_len <= 0) return HDRAC_PLANT_E_ARG;
  return with(p, [&](const auto& plant) {
    message(out, out_len, plant.world().engine_name() + " " + plant.world().engine_version());
    return HDRAC_PLANT_OK;
  });
}

int hdrac_plant_model_forward_dynamics(const hdrac_plant_t* p, const double* q, const double* qd, const double* tau,
                                       double* qdd) {
  if (!p || !q || !qd || !tau || !qdd) return HDRAC_PLANT_E_ARG;
  return std::visit(
      [&](const auto& m) {
        using Vec = robot::VecOf<std::decay_t<decltype(m)>::dof>;
        Eigen::Map<Vec> out(qdd);
        out = robot::forward_dynamics(m, Vec(Eigen::Map<const Vec>(q)), Vec(Eigen::Map<const Vec>(qd)),
                                      Vec(Eigen::Map<const Vec>(tau)), p->gravity);
        return HDRAC_PLANT_OK;
      },
      p->simulated);
}

}  // extern "C"
