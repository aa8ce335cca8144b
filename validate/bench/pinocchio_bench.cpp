// Side-by-side benchmark: hybrid8's generated C against Pinocchio's C++ on the same arm,
// built from the same robot file (the arm's base as three prismatic joints, as in
// validate/reference_pinocchio.py). The model numbers come from bench_model.h, written by
// validate/bench/run.py from the robot TOML. Timings: median over interleaved repetitions of
// the ns per call, each repetition a batch over a set of random states.
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

extern "C" {
#include "h8_robot.h"
}
#include "bench_model.h"

namespace pin = pinocchio;

static pin::SE3 dh_placement(double alpha, double a, double d) {
  Eigen::Matrix3d rx = Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()).toRotationMatrix();
  Eigen::Vector3d t = Eigen::Vector3d(a, 0, 0) + rx * Eigen::Vector3d(0, 0, d);
  return pin::SE3(rx, t);
}

static pin::Model build_model() {
  pin::Model model;
  model.gravity.linear(Eigen::Vector3d(GRAVITY[0], GRAVITY[1], GRAVITY[2]));
  pin::JointIndex parent = 0;
  const char *names[3] = {"px", "py", "pz"};
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    axis[k] = 1.0;
    parent = model.addJoint(parent, pin::JointModelPrismaticUnaligned(axis), pin::SE3::Identity(), names[k]);
    model.appendBodyToJoint(parent, pin::Inertia::Zero(), pin::SE3::Identity());
  }
  for (int i = 0; i < 5; ++i) {
    pin::SE3 placement = dh_placement(DH[i][0], DH[i][1], DH[i][2]);
    if (i == 0) placement.translation()[2] += L0;
    parent = model.addJoint(parent, pin::JointModelRZ(), placement, "j" + std::to_string(i + 1));
    Eigen::Matrix3d inertia;
    inertia << INERTIA[i][0], INERTIA[i][3], INERTIA[i][4], INERTIA[i][3], INERTIA[i][1], INERTIA[i][5],
        INERTIA[i][4], INERTIA[i][5], INERTIA[i][2];
    model.appendBodyToJoint(parent, pin::Inertia(MASS[i], Eigen::Vector3d(COM[i][0], COM[i][1], COM[i][2]), inertia),
                            pin::SE3::Identity());
  }
  model.addFrame(pin::Frame("tool", parent, 0, pin::SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(L3, 0, 0)),
                            pin::OP_FRAME));
  return model;
}

using Clock = std::chrono::steady_clock;
static volatile double sink = 0.0;

int main(int argc, char **argv) {
  const int states = 256, batch = 4096, repetitions = argc > 1 ? std::atoi(argv[1]) : 41;
  pin::Model model = build_model();
  pin::Data data(model);
  const pin::FrameIndex tool = model.getFrameId("tool");
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Eigen::VectorXd> q(states), v(states), a(states);
  std::vector<std::array<double, 5>> theta(states), dtheta(states), ddtheta(states);
  std::vector<std::array<double, 3>> base_acc(states), point(states), axis(states);
  std::vector<std::array<double, 16>> pose(states);
  for (int k = 0; k < states; ++k) {
    q[k] = Eigen::VectorXd(8);
    v[k] = Eigen::VectorXd(8);
    a[k] = Eigen::VectorXd(8);
    for (int j = 0; j < 8; ++j) {
      q[k][j] = j < 3 ? 0.3 * unit(rng) : LIMIT_LO[j - 3] + (LIMIT_HI[j - 3] - LIMIT_LO[j - 3]) * 0.5 * (unit(rng) + 1);
      v[k][j] = unit(rng);
      a[k][j] = 2.0 * unit(rng);
    }
    for (int j = 0; j < 5; ++j) {
      theta[k][j] = q[k][3 + j];
      dtheta[k][j] = v[k][3 + j];
      ddtheta[k][j] = a[k][3 + j];
    }
    for (int j = 0; j < 3; ++j) base_acc[k][j] = a[k][j];
    h8_serial_fk(theta[k].data(), pose[k].data());
    for (int j = 0; j < 3; ++j) {
      point[k][j] = pose[k][4 * j + 3];
      axis[k][j] = pose[k][4 * j];
    }
  }
  // Numerical IK (damped least squares on Pinocchio, one branch) from a perturbed start.
  std::vector<Eigen::VectorXd> start(states);
  for (int k = 0; k < states; ++k) {
    start[k] = q[k];
    for (int j = 3; j < 8; ++j) start[k][j] += 0.2 * unit(rng);
  }
  int dls_iterations = 0, dls_failures = 0;
  auto dls = [&](int k) {
    Eigen::VectorXd qk = start[k];
    pin::SE3 target(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) target.rotation()(r, c) = pose[k][4 * r + c];
      target.translation()[r] = pose[k][4 * r + 3] + q[k][r] + (r == 2 ? L0 : 0.0);
    }
    pin::Data::Matrix6x J(6, 8);
    J.setZero();
    int it = 0;
    for (; it < 100; ++it) {
      pin::forwardKinematics(model, data, qk);
      pin::updateFramePlacement(model, data, tool);
      const pin::SE3 error = data.oMf[tool].actInv(target);
      const Eigen::Matrix<double, 6, 1> e = pin::log6(error).toVector();
      if (e.norm() < 1e-10) break;
      pin::computeFrameJacobian(model, data, qk, tool, pin::LOCAL, J);
      Eigen::Matrix<double, 6, 5> Jr = J.rightCols<5>();
      Eigen::Matrix<double, 6, 6> JJt = Jr * Jr.transpose();
      JJt.diagonal().array() += 1e-10;
      Eigen::Matrix<double, 5, 1> dq = Jr.transpose() * JJt.ldlt().solve(e);
      qk.tail<5>() += dq;
    }
    dls_iterations += it;
    if (it == 100) ++dls_failures;
    sink = sink + qk[3];
  };

  h8_real out16[16], out30[30], tau5[5], fbase[6], sol8[8][5], sol4[4][5];
  const h8_real no_wrench[6] = {0, 0, 0, 0, 0, 0};
  // Each case is timed through a template (no std::function): the call is inlined into the
  // timing loop on both sides, so the harness adds the same few instructions to each.
  std::map<std::string, std::vector<double>> ns;
  std::vector<std::string> order;
  // Counting mode (argv: 0 NAME CALLS): run only case NAME, CALLS times, untimed, for
  // `valgrind --tool=callgrind` instruction counts (repeatable where timings are noisy).
  const std::string only = argc > 3 ? argv[2] : "";
  const int only_calls = argc > 3 ? std::atoi(argv[3]) : 0;
  auto time_case = [&](const std::string &name, int calls, auto &&call) {
    if (!only.empty()) {
      if (name == only)
        for (int i = 0; i < only_calls; ++i) call(i & (states - 1));
      return;
    }
    if (ns.find(name) == ns.end()) order.push_back(name);
    const auto t0 = Clock::now();
    for (int i = 0; i < calls; ++i) call(i & (states - 1));
    const auto t1 = Clock::now();
    ns[name].push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / calls);
  };
  static pin::Data::Matrix6x J(6, 8);
  J.setZero();
  for (int r = 0; r < (only.empty() ? repetitions : 1); ++r) {
    time_case("fk/hybrid8", batch, [&](int k) { h8_serial_fk(theta[k].data(), out16); sink = sink + out16[3]; });
    time_case("fk/pinocchio", batch, [&](int k) {
      pin::forwardKinematics(model, data, q[k]);
      pin::updateFramePlacement(model, data, tool);
      sink = sink + data.oMf[tool].translation()[0];
    });
    time_case("jacobian/hybrid8", batch, [&](int k) { h8_serial_jacobian(theta[k].data(), out30); sink = sink + out30[7]; });
    time_case("jacobian/pinocchio", batch, [&](int k) {
      pin::computeFrameJacobian(model, data, q[k], tool, pin::LOCAL_WORLD_ALIGNED, J);
      sink = sink + J(0, 4);
    });
    time_case("rnea/hybrid8", batch, [&](int k) {
      h8_serial_rnea(theta[k].data(), dtheta[k].data(), ddtheta[k].data(), base_acc[k].data(), no_wrench, tau5, fbase);
      sink = sink + tau5[1] + fbase[2];
    });
    time_case("rnea/pinocchio", batch, [&](int k) { sink = sink + pin::rnea(model, data, q[k], v[k], a[k])[4]; });
    time_case("ik5_all8/hybrid8", batch, [&](int k) { h8_serial_ik5(point[k].data(), axis[k].data(), sol8); sink = sink + sol8[3][1]; });
    time_case("ik6/hybrid8", batch, [&](int k) { h8_serial_ik6(pose[k].data(), sol4); sink = sink + sol4[0][1]; });
    time_case("ik_dls_one_branch/pinocchio", states, dls);
  }
  for (auto &name : order) {
    auto &x = ns[name];
    std::sort(x.begin(), x.end());
    std::printf("%s %.2f %.2f %.2f\n", name.c_str(), x[x.size() / 2], x[x.size() / 4], x[3 * x.size() / 4]);
  }
  std::printf("dls_mean_iterations %.2f\n", double(dls_iterations) / (repetitions * states));
  std::printf("dls_failures %d\n", dls_failures);
  std::printf("sink %g\n", double(sink));
  return 0;
}
