/* C API over the model library: for the Check suites and for other languages. Arrays are row-major.
 * Every function returns 0 on success, a negative code on error (HDRAC_E_*). */
#ifndef HDRAC_ROBOT_MODEL_C_H
#define HDRAC_ROBOT_MODEL_C_H

#ifdef __cplusplus
extern "C" {
#endif

#define HDRAC_OK 0
#define HDRAC_E_ARG -1      /* null pointer or bad argument */
#define HDRAC_E_MODEL -2    /* the model could not be loaded, or lacks the PUMA shape a routine needs */
#define HDRAC_E_RANGE -3    /* out of reach (IK) */

typedef struct hdrac_model hdrac_model_t;

/* Loads a URDF. On failure returns NULL and writes a one-line message into err (if not NULL). */
hdrac_model_t* hdrac_model_load(const char* urdf_path, char* err, int err_len);
void hdrac_model_free(hdrac_model_t* m);
/* Number of joints of the chain: the length of every joint-indexed array below. */
int hdrac_model_num_joints(const hdrac_model_t* m);

/* Figure 3 lengths read back from the URDF: d2, b3, d3, b4, d4, h7 (m). */
int hdrac_model_puma_geometry(const hdrac_model_t* m, double out[6]);
int hdrac_model_limits(const hdrac_model_t* m, double lower[6], double upper[6], double effort[6]);

/* Tool pose: position (m), rotation matrix (row-major 3x3); wrist centre (m). Any output may be NULL. */
int hdrac_model_fk(const hdrac_model_t* m, const double q[6], double tool_pos[3], double tool_rot[9],
                   double wrist_center[3]);
/* Pose of joint frame i (1..6) in the base frame. */
int hdrac_model_frame(const hdrac_model_t* m, const double q[6], int i, double pos[3], double rot[9]);
/* Geometric Jacobian of the tool, base frame, 6x6 [v; w]; wrist-centre linear Jacobian 3x6. */
int hdrac_model_jacobian(const hdrac_model_t* m, const double q[6], double J[36]);
int hdrac_model_wrist_jacobian(const hdrac_model_t* m, const double q[6], double Jw[18]);
/* J^s = blockdiag(R03^T, R05^T) J, computed and in Table I's closed form. */
int hdrac_model_jacobian_s(const hdrac_model_t* m, const double q[6], double Js[36]);
int hdrac_model_jacobian_s_closed_form(const hdrac_model_t* m, const double q[6], double Js[36]);
/* Jdot qdot of the tool (6) and the wrist centre (3). */
int hdrac_model_jdot_qdot(const hdrac_model_t* m, const double q[6], const double qd[6], double tool[6],
                          double wrist[3]);
/* Singularity parameters M, N, S5. */
int hdrac_model_singularity(const hdrac_model_t* m, const double q[6], double* M, double* N, double* S5);
/* Dynamics; gravity is a base-frame vector, m/s^2. */
int hdrac_model_inverse_dynamics(const hdrac_model_t* m, const double q[6], const double qd[6],
                                 const double qdd[6], const double gravity[3], double tau[6]);
int hdrac_model_mass_matrix(const hdrac_model_t* m, const double q[6], double M[36]);
int hdrac_model_forward_dynamics(const hdrac_model_t* m, const double q[6], const double qd[6],
                                 const double tau[6], const double gravity[3], double qdd[6]);
int hdrac_model_energy(const hdrac_model_t* m, const double q[6], const double qd[6], const double gravity[3],
                       double* kinetic, double* potential);
/* Wrist-centre IK on a branch: arm -1 right / +1 left, elbow +1 up / -1 down. Writes q1..q3. */
int hdrac_model_wrist_ik(const hdrac_model_t* m, const double wrist_center[3], int arm, int elbow, double q123[3]);

#ifdef __cplusplus
}
#endif
#endif
