/* C API over the controller core: an opaque handle made once from a URDF and a configuration, one call per
 * tick. hdrac_controller_step allocates nothing and is a pure function of its arguments.
 * Functions return 0 (HDRAC_CTRL_OK) or a negative HDRAC_CTRL_E_* code; step may also return a positive
 * status (HDRAC_CTRL_S_*) with a safe (finite, braking) command written. */
#ifndef HDRAC_CONTROL_CONTROLLER_C_H
#define HDRAC_CONTROL_CONTROLLER_C_H

#ifdef __cplusplus
extern "C" {
#endif

#define HDRAC_CTRL_OK 0
#define HDRAC_CTRL_E_ARG -1    /* null pointer */
#define HDRAC_CTRL_E_CONFIG -2 /* the model could not be loaded or the configuration is invalid */
/* step statuses (the C++ Status values) */
#define HDRAC_CTRL_S_BAD_INPUT 1
#define HDRAC_CTRL_S_SINGULAR 2
#define HDRAC_CTRL_S_ORIENTATION_UNDEFINED 3
#define HDRAC_CTRL_S_NONFINITE_OUTPUT 4

/* Enumerations, in the order of config/include/hdrac/config/config.hpp. */
enum { HDRAC_SCHEME_RAC = 0, HDRAC_SCHEME_DARAC, HDRAC_SCHEME_DRRAC, HDRAC_SCHEME_HDRAC };
enum { HDRAC_VARIANT_DDDLSM = 0, HDRAC_VARIANT_SVD, HDRAC_VARIANT_DLSM };
enum { HDRAC_TASK_POSITION = 0, HDRAC_TASK_POSE };
enum { HDRAC_DAMPING_RHO1 = 0, HDRAC_DAMPING_RHO2, HDRAC_DAMPING_RHO3, HDRAC_DAMPING_RHO4 };
enum { HDRAC_OERR_THETA = 0, HDRAC_OERR_TAN_HALF, HDRAC_OERR_SIN, HDRAC_OERR_SIN_HALF };

typedef struct {
  int scheme, variant, task, damping, orientation_error;
  double rho_max[4]; /* rho1..rho4 */
  double epsilon[4];
  double s5_scale;
  double period, kp, kd, delta;
  double gravity[3];
} hdrac_controller_config_t;

typedef struct {
  double q[6], qd[6];
  double target_position[3];
  double target_orientation[4]; /* w x y z */
  int use_orientation;
  double desired_velocity[6], desired_acceleration[6];
  double hold_q456[3];
} hdrac_controller_input_t;

typedef struct {
  double qdd[6], tau[6];
  double ee_position[3], ee_orientation[4], wrist_center[3], controlled_point[3];
  double target_position[3], target_orientation[4];
  double position_error, orientation_error;
  double singular_values[6];
  double M, N, S5, sigma_min, rho, rho_M, rho_N, rho_S5, rho_r, lyapunov;
} hdrac_controller_output_t;

typedef struct hdrac_controller hdrac_controller_t;

/* The paper's defaults (HDRAC, dddlsm, position task, rho2, 3 ms, Kp 64, Kd 16, delta 0.02, g = -9.81 z). */
void hdrac_controller_config_default(hdrac_controller_config_t* cfg);
/* NULL on failure, with a one-line reason in err (if not NULL). */
hdrac_controller_t* hdrac_controller_create(const char* urdf_path, const hdrac_controller_config_t* cfg, char* err,
                                            int err_len);
void hdrac_controller_free(hdrac_controller_t* c);
int hdrac_controller_step(const hdrac_controller_t* c, const hdrac_controller_input_t* in,
                          hdrac_controller_output_t* out);
/* rho(s) of one damping shape (HDRAC_DAMPING_*), and rho_r of (29). */
double hdrac_damping_factor(int damping, double rho_max, double epsilon, double s);
double hdrac_velocity_damping_rate(double sigma_min, double period, double delta);

#ifdef __cplusplus
}
#endif
#endif
