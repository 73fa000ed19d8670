/* C API over the plant (plant.hpp): one PlantN on the ODE or the MuJoCo world, driven a control period at a
 * time with a torque held over it, for other languages (tools/hdrac agree loads it with ctypes). A plant has
 * n = hdrac_plant_dof() joints (6 or 7, from the URDF); joint vectors hold n entries. Every function returns
 * 0 on success, a negative code on error (HDRAC_PLANT_E_*). */
#ifndef HDRAC_PLANT_PLANT_C_H
#define HDRAC_PLANT_PLANT_C_H

#ifdef __cplusplus
extern "C" {
#endif

#define HDRAC_PLANT_OK 0
#define HDRAC_PLANT_E_ARG -1     /* null pointer or bad argument */
#define HDRAC_PLANT_E_ENGINE -2  /* the engine failed (a diverging or non-finite state) */

typedef struct hdrac_plant hdrac_plant_t;

/* A plant of the URDF's chain from its root to tool_link (NULL: "tool") on `engine` ("ode" or "mujoco"),
 * with gravity (m/s^2, base frame), the control period and the physics step (s, dividing the period), at
 * (q0, qd0). No mismatch (but the payload of hdrac_plant_open_payload), kick, noise, limits or brake: the engine
 * alone under the held torque. On failure
 * returns NULL and writes a one-line message into err (if not NULL). */
hdrac_plant_t* hdrac_plant_open(const char* urdf_path, const char* tool_link, const char* engine,
                                const double gravity[3], double period, double physics_step, const double* q0,
                                const double* qd0, char* err, int err_len);
/* The same with a payload (plant.mismatch.payload): payload_kg, within the scenario key's 0..100 kg, as a
 * point mass at the tool point merged into the last link, on either engine as the daemon's plant does. */
hdrac_plant_t* hdrac_plant_open_payload(const char* urdf_path, const char* tool_link, const char* engine,
                                        const double gravity[3], double period, double physics_step, const double* q0,
                                        const double* qd0, double payload_kg, char* err, int err_len);
/* The same with ODE's error reduction parameter `ode_erp` (0..1; the plant's is 0.8) instead of the plant's;
 * only for engine "ode". */
hdrac_plant_t* hdrac_plant_open_ode_erp(const char* urdf_path, const char* tool_link, const double gravity[3],
                                        double period, double physics_step, const double* q0, const double* qd0,
                                        double ode_erp, char* err, int err_len);
void hdrac_plant_free(hdrac_plant_t* p);
/* The number of joints n (6 or 7); negative on a null plant. */
int hdrac_plant_dof(const hdrac_plant_t* p);
/* One control period with tau (n, N m) held over it. */
int hdrac_plant_step(hdrac_plant_t* p, const double* tau);
/* The state now: q (rad) and qd (rad/s), n each; either may be NULL. */
int hdrac_plant_state(const hdrac_plant_t* p, double* q, double* qd);
/* qdd (n, rad/s^2) = M(q)^-1 (tau - f(q, qd)) of the model the plant simulates (the URDF's, with the payload
 * merged), under the plant's gravity. */
int hdrac_plant_model_forward_dynamics(const hdrac_plant_t* p, const double* q, const double* qd, const double* tau,
                                       double* qdd);
/* The engine's name and library version ("ode 0.16.2"), NUL-terminated into out. */
int hdrac_plant_engine(const hdrac_plant_t* p, char* out, int out_len);

#ifdef __cplusplus
}
#endif
#endif
