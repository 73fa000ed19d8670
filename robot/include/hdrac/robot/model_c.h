/* C API over the model library: for the Check suites and for other languages. Arrays are row-major.
 * A model has n = hdrac_model_dof() joints (6 or 7, from the URDF): joint vectors hold n entries, the
 * Jacobian 6 x n, the wrist Jacobian 3 x n, the mass matrix n x n. Every function returns 0 on success, a
 * negative code on error (HDRAC_E_*). */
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

/* Loads a URDF, the chain from its root link to the link named "tool". On failure returns NULL and writes a
 * one-line message into err (if not NULL). */
hdrac_model_t* hdrac_model_load(const char* urdf_path, char* err, int err_len);
/* The same with another tool link (NULL: "tool"). */
hdrac_model_t* hdrac_model_load_tool(const char* urdf_path, const char* tool_link, char* err, int err_len);
void hdrac_model_free(hdrac_model_t* m);
/* The number of joints n (6 or 7); negative on a null model. */
int hdrac_model_dof(const hdrac_model_t* m);
/* Index (0-based) of the joint frame whose origin is the wrist point (3 for the PUMA). */
int hdrac_model_wrist_frame(const hdrac_model_t* m);

/* Figure 3 lengths read back from the URDF: d2, b3, d3, b4, d4, h7 (m). HDRAC_E_MODEL unless a PUMA. */
int hdrac_model_puma_geometry(const hdrac_model_t* m, double out[6]);
/* Joint limits, n each; any output may be NULL. */
int hdrac_model_limits(const hdrac_model_t* m, double* lower, double* upper, double* effort);

/* Tool pose: position (m), rotation matrix (row-major 3x3); wrist centre (m). Any output may be NULL. */
int hdrac_model_fk(const hdrac_model_t* m, const double* q, double tool_pos[3], double tool_rot[9],
                   double wrist_center[3]);
/* Pose of joint frame i (1..n, its z the joint axis) in the base frame. */
int hdrac_model_frame(const hdrac_model_t* m, const double* q, int i, double pos[3], double rot[9]);
/* Pose of the URDF frame of the child link of joint i (1..n): joint frame i unless the URDF axis is not z. */
int hdrac_model_link_frame(const hdrac_model_t* m, const double* q, int i, double pos[3], double rot[9]);
/* Geometric Jacobian of the tool, base frame, 6 x n [v; w]; wrist-centre linear Jacobian 3 x n. */
int hdrac_model_jacobian(const hdrac_model_t* m, const double* q, double* J);
int hdrac_model_wrist_jacobian(const hdrac_model_t* m, const double* q, double* Jw);
/* J^s = blockdiag(R03^T, R05^T) J, computed and in Table I's closed form (6 joints; closed form: PUMA). */
int hdrac_model_jacobian_s(const hdrac_model_t* m, const double* q, double Js[36]);
int hdrac_model_jacobian_s_closed_form(const hdrac_model_t* m, const double* q, double Js[36]);
/* Jdot qdot of the tool (6) and the wrist centre (3). */
int hdrac_model_jdot_qdot(const hdrac_model_t* m, const double* q, const double* qd, double tool[6],
                          double wrist[3]);
/* Singularity parameters M, N, S5 (PUMA). */
int hdrac_model_singularity(const hdrac_model_t* m, const double* q, double* M, double* N, double* S5);
/* Dynamics; gravity is a base-frame vector, m/s^2. */
int hdrac_model_inverse_dynamics(const hdrac_model_t* m, const double* q, const double* qd, const double* qdd,
                                 const double gravity[3], double* tau);
int hdrac_model_mass_matrix(const hdrac_model_t* m, const double* q, double* M);
int hdrac_model_forward_dynamics(const hdrac_model_t* m, const double* q, const double* qd, const double* tau,
                                 const double gravity[3], double* qdd);
int hdrac_model_energy(const hdrac_model_t* m, const double* q, const double* qd, const double gravity[3],
                       double* kinetic, double* potential);
/* Wrist-centre IK on a branch (PUMA): arm -1 right / +1 left, elbow +1 up / -1 down. Writes q1..q3. */
int hdrac_model_wrist_ik(const hdrac_model_t* m, const double wrist_center[3], int arm, int elbow, double q123[3]);

#ifdef __cplusplus
}
#endif
#endif
