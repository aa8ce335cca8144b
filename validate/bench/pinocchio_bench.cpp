// Side-by-side benchmark: hybrid8's generated C against Pinocchio's C++ on the same arm, both
// from the same robot file (bench_model.h, written by validate/bench/run.py). The Pinocchio side
// is pinocchio_side.cpp (models, interface pin_side.h); this file holds the states, the hybrid8
// side (only the public h8_* functions of h8_robot.h are called), the agreement check and the
// timing. No Pinocchio or Eigen header is included here.
//
// The program first checks that both sides compute the same numbers (prints "agree NAME ERR";
// FK and Jacobian: max abs difference; RNEA: max abs difference over max |value|), then times
// each case in short interleaved batches of equal duration (about BATCH_NS of thread CPU time
// each, calibrated per case), the order of the cases shuffled in every round, until SECONDS
// of wall time have passed (a loaded machine gives fewer rounds, not a longer run).
//
// Usage:  pinocchio_bench SECONDS [BATCH_NS]   timed run: one line per case
//             "case NAME BATCHES CALLS_PER_BATCH MEDIAN Q1 Q3 MIN MAX" (ns per call), then
//             "ratio NAME MEDIAN Q1 Q3" of Pinocchio's time over ours within each round
//         pinocchio_bench count NAME CALLS      run NAME CALLS times, untimed (for callgrind)
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

extern "C" {
#include "h8_robot.h"
#include "h8iso_robot.h"  // the same generated C compiled without contraction (run.py renames it)
#include "pin_side.h"
}
#include "bench_model.h"

static double clock_ns(clockid_t clock) {
  struct timespec t;
  clock_gettime(clock, &t);
  return 1e9 * double(t.tv_sec) + double(t.tv_nsec);
}
static double thread_ns() { return clock_ns(CLOCK_THREAD_CPUTIME_ID); }  // what a batch costs
static double wall_ns() { return clock_ns(CLOCK_MONOTONIC); }           // how long the run lasts

enum { STATES = 256 };  // a power of two: the state index is i & (STATES - 1)

// States: joint angles uniform over +-180 deg; rates, accelerations and the platform's
// acceleration uniform over +-2 rad/s, +-5 rad/s^2, +-3 m/s^2.
static double theta[STATES][5], dtheta[STATES][5], ddtheta[STATES][5];
static double base_pos[STATES][3], base_vel[STATES][3], base_acc[STATES][3];
static double point[STATES][3], axis[STATES][3];                   // arm task, arm base frame
static double hp[STATES][3], hpoint[STATES][3], haxis[STATES][3];  // hybrid task, ground frame

// The hybrid8 side: each batch a template on the function called, so that the same loop times
// the generated C (h8_) and its copy compiled without contraction (h8iso_, renamed by run.py);
// the function is a template argument, so the call is as direct as a named one.
template <decltype(&h8_serial_fk) fk>
static double fk_batch(int calls) {
  double T[16], sink = 0;
  for (int i = 0; i < calls; ++i) {
    fk(theta[i & (STATES - 1)], T);
    sink += T[3];
  }
  return sink;
}

template <decltype(&h8_serial_jacobian) jacobian>
static double jacobian_batch(int calls) {
  double J[30], sink = 0;
  for (int i = 0; i < calls; ++i) {
    jacobian(theta[i & (STATES - 1)], J);
    sink += J[7];
  }
  return sink;
}

template <decltype(&h8_serial_rnea) rnea>
static double rnea_batch(int calls) {
  double tau[5], f_base[6], sink = 0;
  for (int i = 0; i < calls; ++i) {
    const int k = i & (STATES - 1);
    rnea(theta[k], dtheta[k], ddtheta[k], base_acc[k], NULL, tau, f_base);
    sink += tau[1] + f_base[2];
  }
  return sink;
}

template <decltype(&h8_serial_ik5) serial_ik5>
static double ik5_8_batch(int calls) {
  double sol[8][5], sink = 0;
  for (int i = 0; i < calls; ++i) {
    const int k = i & (STATES - 1);
    serial_ik5(point[k], axis[k], sol);
    sink += sol[3][1];
  }
  return sink;
}

template <decltype(&h8_ik5) ik5>
static double ik5_64_batch(int calls) {
  double legs[8][3], arm[8][5], sink = 0;
  for (int i = 0; i < calls; ++i) {
    const int k = i & (STATES - 1);
    ik5(hp[k], hpoint[k], haxis[k], legs, arm);
    sink += arm[5][2] + legs[6][1];
  }
  return sink;
}

template <decltype(&h8_serial_mass_matrix) mass_matrix>
static double mass_matrix_batch(int calls) {
  double M[25], sink = 0;
  for (int i = 0; i < calls; ++i) {
    mass_matrix(theta[i & (STATES - 1)], M);
    sink += M[8];
  }
  return sink;
}

template <decltype(&h8_serial_gravity) gravity>
static double gravity_batch(int calls) {
  double g[5], sink = 0;
  for (int i = 0; i < calls; ++i) {
    gravity(theta[i & (STATES - 1)], g);
    sink += g[1];
  }
  return sink;
}

static const double still[3] = {0, 0, 0};  // base_acc of the still-platform cases

template <decltype(&h8_serial_forward_dynamics) forward_dynamics>
static double fd_batch(int calls) {
  double dd[5], sink = 0;
  for (int i = 0; i < calls; ++i) {
    const int k = i & (STATES - 1);
    forward_dynamics(theta[k], dtheta[k], ddtheta[k], still, NULL, dd);
    sink += dd[2];
  }
  return sink;
}

template <decltype(&h8_serial_regressor) regressor>
static double regressor_batch(int calls) {
  double Y[5 * H8_SERIAL_BASE], sink = 0;
  for (int i = 0; i < calls; ++i) {
    const int k = i & (STATES - 1);
    regressor(theta[k], dtheta[k], ddtheta[k], still, Y);
    sink += Y[23];
  }
  return sink;
}

// The whole robot (actuator coordinates, closed chain): forward dynamics at the hybrid states.
static double hq[STATES][8], hdq[STATES][8], htau[STATES][8];
template <decltype(&h8_forward_dynamics) forward_dynamics>
static double hybrid_fd_batch(int calls) {
  double dd[8], sink = 0;
  for (int i = 0; i < calls; ++i) {
    const int k = i & (STATES - 1);
    forward_dynamics(hq[k], hdq[k], htau[k], NULL, dd);
    sink += dd[4];
  }
  return sink;
}

static double none_batch(int) { return 0; }

struct Case {
  const char *name;
  double (*batch)(int calls);
};

static const Case CASES[] = {
    {"fk/hybrid8", fk_batch<h8_serial_fk>},           {"fk/pinocchio", pin_fk_batch},
    {"jacobian/hybrid8", jacobian_batch<h8_serial_jacobian>}, {"jacobian/pinocchio", pin_jacobian_batch},
    {"rnea/hybrid8", rnea_batch<h8_serial_rnea>},     {"rnea/pinocchio", pin_rnea_batch},
    {"ik5_8/hybrid8", ik5_8_batch<h8_serial_ik5>},   {"ik5_64/hybrid8", ik5_64_batch<h8_ik5>},
    {"fk/hybrid8-iso", fk_batch<h8iso_serial_fk>},   {"jacobian/hybrid8-iso", jacobian_batch<h8iso_serial_jacobian>},
    {"rnea/hybrid8-iso", rnea_batch<h8iso_serial_rnea>}, {"ik5_8/hybrid8-iso", ik5_8_batch<h8iso_serial_ik5>},
    {"ik5_64/hybrid8-iso", ik5_64_batch<h8iso_ik5>},
    {"mass_matrix/hybrid8", mass_matrix_batch<h8_serial_mass_matrix>}, {"mass_matrix/pinocchio", pin_crba_batch},
    {"gravity/hybrid8", gravity_batch<h8_serial_gravity>}, {"gravity/pinocchio", pin_gravity_batch},
    {"forward_dynamics/hybrid8", fd_batch<h8_serial_forward_dynamics>}, {"forward_dynamics/pinocchio", pin_aba_batch},
    {"regressor/hybrid8", regressor_batch<h8_serial_regressor>}, {"regressor/pinocchio", pin_regressor_batch},
    {"hybrid_forward_dynamics/hybrid8", hybrid_fd_batch<h8_forward_dynamics>},
    {"none", none_batch},
};
static const size_t N_CASES = sizeof(CASES) / sizeof(CASES[0]) - 1;  // "none": counting only

static double quantile(std::vector<double> x, double q) {
  std::sort(x.begin(), x.end());
  const double pos = q * double(x.size() - 1);
  const size_t lo = size_t(pos);
  const size_t hi = std::min(lo + 1, x.size() - 1);
  return x[lo] + (pos - double(lo)) * (x[hi] - x[lo]);
}

static int make_states(std::mt19937_64 &rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int k = 0; k < STATES; ++k) {
    for (int j = 0; j < 5; ++j) {
      theta[k][j] = M_PI * unit(rng);
      dtheta[k][j] = 2.0 * unit(rng);
      ddtheta[k][j] = 5.0 * unit(rng);
    }
    for (int j = 0; j < 3; ++j) {
      base_pos[k][j] = 0.3 * unit(rng);  // the platform's position and velocity change no torque
      base_vel[k][j] = unit(rng);
      base_acc[k][j] = 3.0 * unit(rng);
    }
    double T[16];
    if (h8_serial_fk(theta[k], T) != 0) return 3;
    for (int j = 0; j < 3; ++j) {
      point[k][j] = T[4 * j + 3];
      axis[k][j] = T[4 * j];
    }
    // Hybrid task: actuator angles uniform within their limits until the robot assembles.
    for (int attempt = 0;; ++attempt) {
      if (attempt > 1000) return 3;
      double phi[3], p[3];
      for (int j = 0; j < 3; ++j) phi[j] = PHI_LO[j] + (PHI_HI[j] - PHI_LO[j]) * 0.5 * (unit(rng) + 1.0);
      if (h8_fk(phi, theta[k], MODE, p, T) != 0) continue;
      for (int j = 0; j < 3; ++j) {
        hp[k][j] = p[j];
        hpoint[k][j] = T[4 * j + 3];
        haxis[k][j] = T[4 * j];
      }
      double legs[8][3], arm[8][5];
      if (h8_ik5(hp[k], hpoint[k], haxis[k], legs, arm) != 8) continue;
      for (int j = 0; j < 3; ++j) hq[k][j] = phi[j];
      for (int j = 0; j < 5; ++j) hq[k][3 + j] = theta[k][j];
      for (int j = 0; j < 8; ++j) {
        hdq[k][j] = 0.5 * unit(rng);
        htau[k][j] = 20.0 * unit(rng);
      }
      break;
    }
  }
  pin_setup(STATES, &theta[0][0], &dtheta[0][0], &ddtheta[0][0], &base_pos[0][0], &base_vel[0][0], &base_acc[0][0]);
  return 0;
}

static void agreement() {
  double fk_err = 0, jac_err = 0, tau_err = 0, force_err = 0, tau_scale = 0, force_scale = 0;
  for (int k = 0; k < STATES; ++k) {
    double T[16], Tp[16], J[30], Jp[30], tau[5], fb[6], t8[8];
    h8_serial_fk(theta[k], T);
    pin_fk(k, Tp);
    for (int i = 0; i < 16; ++i) fk_err = std::max(fk_err, std::fabs(T[i] - Tp[i]));
    h8_serial_jacobian(theta[k], J);
    pin_jacobian(k, Jp);
    for (int i = 0; i < 30; ++i) jac_err = std::max(jac_err, std::fabs(J[i] - Jp[i]));
    h8_serial_rnea(theta[k], dtheta[k], ddtheta[k], base_acc[k], NULL, tau, fb);
    pin_rnea(k, t8);
    for (int j = 0; j < 5; ++j) {
      tau_err = std::max(tau_err, std::fabs(t8[3 + j] - tau[j]));
      tau_scale = std::max(tau_scale, std::fabs(tau[j]));
    }
    for (int j = 0; j < 3; ++j) {
      force_err = std::max(force_err, std::fabs(t8[j] + fb[j]));
      force_scale = std::max(force_scale, std::fabs(fb[j]));
    }
  }
  std::printf("agree fk %.3g\nagree jacobian %.3g\nagree rnea_tau %.3g\nagree rnea_force %.3g\n", fk_err, jac_err,
              tau_err / tau_scale, force_err / force_scale);
  // The dynamics for control, relative to the largest |value| of each.
  double errs[4] = {0, 0, 0, 0}, scales[4] = {0, 0, 0, 0};
  for (int k = 0; k < STATES; ++k) {
    double M[25], Mp[25], g[5], gp[5], dd[5], ddp[5], Yb[5 * H8_SERIAL_BASE], Yp[250];
    h8_serial_mass_matrix(theta[k], M);
    pin_crba(k, Mp);
    h8_serial_gravity(theta[k], g);
    pin_gravity(k, gp);
    h8_serial_forward_dynamics(theta[k], dtheta[k], ddtheta[k], still, NULL, dd);
    pin_aba(k, ddp);
    h8_serial_regressor(theta[k], dtheta[k], ddtheta[k], still, Yb);
    pin_regressor(k, Yp);
    for (int i = 0; i < 25; ++i) errs[0] = std::max(errs[0], std::fabs(M[i] - Mp[i])), scales[0] = std::max(scales[0], std::fabs(Mp[i]));
    for (int i = 0; i < 5; ++i) {
      errs[1] = std::max(errs[1], std::fabs(g[i] - gp[i]));
      scales[1] = std::max(scales[1], std::fabs(gp[i]));
      errs[2] = std::max(errs[2], std::fabs(dd[i] - ddp[i]));
      scales[2] = std::max(scales[2], std::fabs(ddp[i]));
      for (int c = 0; c < H8_SERIAL_BASE; ++c) {   // the base columns are standard columns
        errs[3] = std::max(errs[3], std::fabs(Yb[i * H8_SERIAL_BASE + c] - Yp[50 * i + SERIAL_KEPT[c]]));
        scales[3] = std::max(scales[3], std::fabs(Yp[50 * i + SERIAL_KEPT[c]]));
      }
    }
  }
  std::printf("agree mass_matrix %.3g\nagree gravity %.3g\nagree forward_dynamics %.3g\nagree regressor %.3g\n",
              errs[0] / scales[0], errs[1] / scales[1], errs[2] / scales[2], errs[3] / scales[3]);
}

int main(int argc, char **argv) {
  const bool counting = argc > 1 && std::strcmp(argv[1], "count") == 0;
  if (argc < 2 || (counting && argc < 4)) {
    std::fprintf(stderr, "usage: %s SECONDS [BATCH_NS] | count NAME CALLS\n", argv[0]);
    return 2;
  }
  std::mt19937_64 rng(20261215);
  if (make_states(rng) != 0) {
    std::fprintf(stderr, "%s: could not build the benchmark states\n", argv[0]);
    return 3;
  }
  volatile double sink = 0;
  if (counting) {
    for (const Case &c : CASES)
      if (std::strcmp(c.name, argv[2]) == 0) sink = sink + c.batch(std::atoi(argv[3]));
    return 0;
  }
  std::printf("build %s\n", pin_build());
  agreement();

  const double seconds = std::atof(argv[1]);
  const double batch_ns = argc > 2 ? std::atof(argv[2]) : 2e6;
  // Calibration: calls per batch so that each batch takes about batch_ns of CPU time.
  std::vector<int> calls(N_CASES);
  for (size_t c = 0; c < N_CASES; ++c) {
    int n = 16;
    double dt = 0;
    for (;;) {
      const double t0 = thread_ns();
      sink = sink + CASES[c].batch(n);
      dt = thread_ns() - t0;
      if (dt > 0.25 * batch_ns || n > (1 << 26)) break;
      n *= 2;
    }
    calls[c] = std::max(1, int(std::lround(batch_ns * n / dt)));
  }
  std::vector<std::vector<double>> ns(N_CASES);
  std::vector<size_t> order(N_CASES);
  for (size_t c = 0; c < N_CASES; ++c) order[c] = c;
  const double start = wall_ns();
  while (wall_ns() - start < seconds * 1e9) {
    std::shuffle(order.begin(), order.end(), rng);
    for (size_t c : order) {
      const double t0 = thread_ns();
      sink = sink + CASES[c].batch(calls[c]);
      ns[c].push_back((thread_ns() - t0) / calls[c]);
    }
  }
  for (size_t c = 0; c < N_CASES; ++c) {
    const auto &x = ns[c];
    std::printf("case %s %zu %d %.3f %.3f %.3f %.3f %.3f\n", CASES[c].name, x.size(), calls[c], quantile(x, 0.5),
                quantile(x, 0.25), quantile(x, 0.75), quantile(x, 0.0), quantile(x, 1.0));
  }
  // Ratios within each round (the two sides' batches of one round ran within a few ms).
  for (size_t p = 0; p < N_CASES; ++p) {
    const std::string name = CASES[p].name;
    const size_t slash = name.find("/pinocchio");
    if (slash == std::string::npos) continue;
    for (size_t h = 0; h < N_CASES; ++h)
      for (const char *variant : {"/hybrid8", "/hybrid8-iso"})
        if (name.substr(0, slash) + variant == CASES[h].name) {
          std::vector<double> ratio(ns[p].size());
          for (size_t r = 0; r < ratio.size(); ++r) ratio[r] = ns[p][r] / ns[h][r];
          std::printf("ratio %s%s %.4f %.4f %.4f\n", name.substr(0, slash).c_str(), variant + 8,
                      quantile(ratio, 0.5), quantile(ratio, 0.25), quantile(ratio, 0.75));
        }
  }
  std::printf("sink %g\n", double(sink));
  return 0;
}
