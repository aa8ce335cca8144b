/* The Pinocchio side of the benchmark (pinocchio_side.cpp), behind a plain interface so that the
 * long compilation of Pinocchio's headers is cached apart from the generated C. States are
 * copied in once; each batch function runs `calls` evaluations over states i & (states - 1)
 * with the Pinocchio call inlined into its loop and returns a value to keep them alive. */
#ifndef BENCH_PIN_SIDE_H
#define BENCH_PIN_SIDE_H

/* theta, dtheta, ddtheta: [states][5] arm joints (rad, rad/s, rad/s^2); base_pos, base_vel,
 * base_acc: [states][3] the platform's (arm base's) position, velocity, acceleration (m, m/s,
 * m/s^2), ground axes. states: a power of two. */
void pin_setup(int states, const double *theta, const double *dtheta, const double *ddtheta,
               const double *base_pos, const double *base_vel, const double *base_acc);
/* For the agreement check, state k: tool pose T[16] (row-major, arm base frame), Jacobian
 * J[30] (row-major 6x5, tool point, base axes: LOCAL_WORLD_ALIGNED), tau[8] (prismatic x, y, z,
 * then the arm's 5 joints; N, N m). */
void pin_fk(int k, double T[16]);
void pin_jacobian(int k, double J[30]);
void pin_rnea(int k, double tau[8]);
double pin_fk_batch(int calls);
double pin_jacobian_batch(int calls);
double pin_rnea_batch(int calls);
/* The arm on a still platform (fixed base, the robot file's gravity), state k: mass matrix
 * M[25] (row-major), gravity torques g[5], forward dynamics ddq[5] under the torques ddtheta
 * (read as N m), the standard regressor Y[250] (5 x 50, Pinocchio's parameter order). */
void pin_crba(int k, double M[25]);
void pin_gravity(int k, double g[5]);
void pin_aba(int k, double ddq[5]);
void pin_regressor(int k, double Y[250]);
double pin_crba_batch(int calls);
double pin_gravity_batch(int calls);
double pin_aba_batch(int calls);
double pin_regressor_batch(int calls);
const char *pin_build(void); /* "headers" or "wheel library" */

#endif
