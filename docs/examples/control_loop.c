/* A firmware control loop built on the generated C (docs/dynamics.md): gravity
 * compensation while the robot holds a pose, then computed-torque tracking of a joint
 * trajectory, closed here through the generated forward dynamics as the "plant".
 *
 * Build (from the repository root; add -DH8_FLOAT for the float build):
 *   cc -std=c99 -O2 -Igenerated/c docs/examples/control_loop.c generated/c/h8_robot.c -lm
 * No heap, no globals of the library: each call takes its inputs and writes its outputs, and
 * returns 0 or a negative H8_E_* status that the loop must handle (stop the drives). */
#include <math.h>
#include <stdio.h>

#include "h8_robot.h"

#define N 8            /* q = (phi1..3, theta1..5) */

/* Gravity compensation: the torques that hold the robot at q. */
static int hold(const h8_real q[N], h8_real tau[N])
{
    return h8_gravity(q, tau);
}

/* One computed-torque step: tau = M(q) (ddq_d + Kd (dq_d - dq) + Kp (q_d - q)) + h(q, dq). */
static int computed_torque(const h8_real q[N], const h8_real dq[N], const h8_real q_d[N],
                           const h8_real dq_d[N], const h8_real ddq_d[N], h8_real kp,
                           h8_real kd, h8_real tau[N])
{
    h8_real M[N * N], h[N], a[N];
    int i, j, status;
    if ((status = h8_mass_matrix(q, M)) < 0) return status;
    if ((status = h8_nle(q, dq, h)) < 0) return status;
    for (i = 0; i < N; ++i)
        a[i] = ddq_d[i] + kd * (dq_d[i] - dq[i]) + kp * (q_d[i] - q[i]);
    for (i = 0; i < N; ++i) {
        h8_real sum = h[i];
        for (j = 0; j < N; ++j) sum += M[i * N + j] * a[j];
        tau[i] = sum;
    }
    return 0;
}

/* The reference: the paper's example configuration (deg) plus small sinusoids. */
static void reference(double t, h8_real q[N], h8_real dq[N], h8_real ddq[N])
{
    static const double centre[N] = {70, 85, 65, 45, 50, 160, 60, 35};
    static const double amplitude[N] = {4, 3, 4, 15, 10, 6, 20, 15};
    static const double omega[N] = {1.5, 2.0, 1.7, 1.2, 1.8, 2.5, 3.0, 2.7};
    const double rad = 3.14159265358979323846 / 180.0;
    int i;
    for (i = 0; i < N; ++i) {
        double w = omega[i], s = sin(w * t), c = cos(w * t);
        q[i] = (h8_real)((centre[i] + amplitude[i] * s) * rad);
        dq[i] = (h8_real)(amplitude[i] * rad * w * c);
        ddq[i] = (h8_real)(-amplitude[i] * rad * w * w * s);
    }
}

int main(void)
{
    h8_real q[N], dq[N], ddq[N], q_d[N], dq_d[N], ddq_d[N], tau[N], g[N], acc[N];
    const double dt = 1e-3;
    double worst_hold = 0, worst_start = 0, worst_end = 0;
    int i, k, status;

    /* 1. Holding: with the gravity torques the robot does not accelerate. */
    reference(0.0, q, dq, ddq);
    for (i = 0; i < N; ++i) dq[i] = 0;
    if ((status = hold(q, g)) < 0) { printf("gravity failed: %d\n", status); return 1; }
    if ((status = h8_forward_dynamics(q, dq, g, NULL, acc)) < 0) {
        printf("forward dynamics failed: %d\n", status);
        return 1;
    }
    for (i = 0; i < N; ++i) worst_hold = fmax(worst_hold, fabs((double)acc[i]));

    /* 2. Tracking from an initial error of 2 degrees per joint, 1 kHz for 2 s. */
    reference(0.0, q_d, dq_d, ddq_d);
    for (i = 0; i < N; ++i) { q[i] = q_d[i] + (h8_real)(2.0 * 3.14159265358979 / 180.0); dq[i] = 0; }
    for (k = 0; k < 2000; ++k) {
        double t = k * dt;
        reference(t, q_d, dq_d, ddq_d);
        if ((status = computed_torque(q, dq, q_d, dq_d, ddq_d, 400, 40, tau)) < 0 ||
            (status = h8_forward_dynamics(q, dq, tau, NULL, acc)) < 0) {
            printf("step %d failed: %d\n", k, status);
            return 1;
        }
        for (i = 0; i < N; ++i) {           /* semi-implicit Euler: the plant */
            double e = fabs((double)(q_d[i] - q[i]));
            if (k == 0) worst_start = fmax(worst_start, e);
            if (k >= 1500) worst_end = fmax(worst_end, e);
            dq[i] += (h8_real)(dt * acc[i]);
            q[i] += (h8_real)(dt * dq[i]);
        }
    }
    printf("hold_max_acceleration %.3e\ntracking_error_start %.3e\ntracking_error_end %.3e\n",
           worst_hold, worst_start, worst_end);
    return 0;
}
