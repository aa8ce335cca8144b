// The Pinocchio side of the benchmark (interface: pin_side.h). Models built from the robot file's
// numbers (bench_model.h, written by validate/bench/run.py), with Pinocchio's fastest joint types
// and the arm's modified-DH frames as fixed placements:
//   arm5: 5 JointModelRZ, joint i placed at RotX(alpha_{i-1}) TransX(a_{i-1}) TransZ(d_i) in its
//         parent, a "tool" frame TransX(L3) on joint 5: the function of h8_serial_fk and
//         h8_serial_jacobian (arm base frame);
//   arm8: JointModelPX, PY, PZ (massless) then the same arm with its base L0 above the
//         platform: the arm on its translating base, the function of h8_serial_rnea (the
//         prismatic joints' torques are -f_base[0..2]).
// Compiled twice by run.py: from the headers alone (no PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION:
// every algorithm is instantiated here, with the harness's flags), and against the wheel's
// precompiled libpinocchio_default (with it: the extern-template declarations send
// forwardKinematics, computeFrameJacobian and rnea to the library).
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <string>
#include <vector>

extern "C" {
#include "pin_side.h"
}
#include "bench_model.h"

namespace pin = pinocchio;

namespace {

pin::SE3 dh_placement(double alpha, double a, double d) {
  Eigen::Matrix3d rx = Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()).toRotationMatrix();
  Eigen::Vector3d t = Eigen::Vector3d(a, 0, 0) + rx * Eigen::Vector3d(0, 0, d);
  return pin::SE3(rx, t);
}

// The arm's 5 revolute joints appended to `parent`; returns the tool frame's index.
pin::FrameIndex add_arm(pin::Model &model, pin::JointIndex parent, double base_offset) {
  for (int i = 0; i < 5; ++i) {
    pin::SE3 placement = dh_placement(DH[i][0], DH[i][1], DH[i][2]);
    if (i == 0) placement.translation()[2] += base_offset;
    parent = model.addJoint(parent, pin::JointModelRZ(), placement, "j" + std::to_string(i + 1));
    Eigen::Matrix3d inertia;
    inertia << INERTIA[i][0], INERTIA[i][3], INERTIA[i][4], INERTIA[i][3], INERTIA[i][1], INERTIA[i][5],
        INERTIA[i][4], INERTIA[i][5], INERTIA[i][2];
    model.appendBodyToJoint(parent, pin::Inertia(MASS[i], Eigen::Vector3d(COM[i][0], COM[i][1], COM[i][2]), inertia),
                            pin::SE3::Identity());
  }
  return model.addFrame(
      pin::Frame("tool", parent, 0, pin::SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(L3, 0, 0)), pin::OP_FRAME));
}

struct Side {
  pin::Model arm5, arm8;
  pin::FrameIndex tool = 0;
  pin::Data data5, data8;
  pin::Data::Matrix6x J;
  std::vector<Eigen::VectorXd> q5, v5, a5, q8, v8, a8;
  int mask = 0;

  Side(int states, const double *theta, const double *dtheta, const double *ddtheta, const double *base_pos,
       const double *base_vel, const double *base_acc) {
    arm5.gravity.linear(Eigen::Vector3d(GRAVITY[0], GRAVITY[1], GRAVITY[2]));
    tool = add_arm(arm5, 0, 0.0);
    arm8.gravity.linear(Eigen::Vector3d(GRAVITY[0], GRAVITY[1], GRAVITY[2]));
    pin::JointIndex parent = arm8.addJoint(0, pin::JointModelPX(), pin::SE3::Identity(), "px");
    parent = arm8.addJoint(parent, pin::JointModelPY(), pin::SE3::Identity(), "py");
    parent = arm8.addJoint(parent, pin::JointModelPZ(), pin::SE3::Identity(), "pz");
    add_arm(arm8, parent, L0);
    data5 = pin::Data(arm5);
    data8 = pin::Data(arm8);
    J = pin::Data::Matrix6x::Zero(6, 5);
    mask = states - 1;
    for (int k = 0; k < states; ++k) {
      Eigen::VectorXd q(5), qq(8), v(8), a(8);
      for (int j = 0; j < 5; ++j) {
        q[j] = qq[3 + j] = theta[5 * k + j];
        v[3 + j] = dtheta[5 * k + j];
        a[3 + j] = ddtheta[5 * k + j];
      }
      for (int j = 0; j < 3; ++j) {
        qq[j] = base_pos[3 * k + j];
        v[j] = base_vel[3 * k + j];
        a[j] = base_acc[3 * k + j];
      }
      q5.push_back(q);
      v5.push_back(v.tail(5));
      a5.push_back(a.tail(5));
      q8.push_back(qq);
      v8.push_back(v);
      a8.push_back(a);
    }
  }
};

Side *side = nullptr;

}  // namespace

extern "C" {

void pin_setup(int states, const double *theta, const double *dtheta, const double *ddtheta, const double *base_pos,
               const double *base_vel, const double *base_acc) {
  delete side;
  side = new Side(states, theta, dtheta, ddtheta, base_pos, base_vel, base_acc);
}

void pin_fk(int k, double T[16]) {
  pin::forwardKinematics(side->arm5, side->data5, side->q5[k]);
  pin::updateFramePlacement(side->arm5, side->data5, side->tool);
  const Eigen::Matrix4d M = side->data5.oMf[side->tool].toHomogeneousMatrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T[4 * r + c] = M(r, c);
}

void pin_jacobian(int k, double J[30]) {
  side->J.setZero();
  pin::computeFrameJacobian(side->arm5, side->data5, side->q5[k], side->tool, pin::LOCAL_WORLD_ALIGNED, side->J);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 5; ++c) J[5 * r + c] = side->J(r, c);
}

void pin_rnea(int k, double tau[8]) {
  const Eigen::VectorXd &t = pin::rnea(side->arm8, side->data8, side->q8[k], side->v8[k], side->a8[k]);
  for (int j = 0; j < 8; ++j) tau[j] = t[j];
}

double pin_fk_batch(int calls) {
  Side &s = *side;
  double sink = 0;
  for (int i = 0; i < calls; ++i) {
    pin::forwardKinematics(s.arm5, s.data5, s.q5[i & s.mask]);
    pin::updateFramePlacement(s.arm5, s.data5, s.tool);
    sink += s.data5.oMf[s.tool].translation()[0];
  }
  return sink;
}

double pin_jacobian_batch(int calls) {
  Side &s = *side;
  double sink = 0;
  for (int i = 0; i < calls; ++i) {
    pin::computeFrameJacobian(s.arm5, s.data5, s.q5[i & s.mask], s.tool, pin::LOCAL_WORLD_ALIGNED, s.J);
    sink += s.J(0, 4);
  }
  return sink;
}

double pin_rnea_batch(int calls) {
  Side &s = *side;
  double sink = 0;
  for (int i = 0; i < calls; ++i) sink += pin::rnea(s.arm8, s.data8, s.q8[i & s.mask], s.v8[i & s.mask], s.a8[i & s.mask])[4];
  return sink;
}

// The arm on a still platform (arm5, the robot file's gravity): the quantities of
// h8_serial_mass_matrix, h8_serial_gravity, h8_serial_forward_dynamics (base_acc = 0; the
// torques are the states' ddtheta read as N m) and h8_serial_regressor (base_acc = 0).
void pin_crba(int k, double M[25]) {
  pin::crba(side->arm5, side->data5, side->q5[k]);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c) M[5 * r + c] = r <= c ? side->data5.M(r, c) : side->data5.M(c, r);
}

void pin_gravity(int k, double g[5]) {
  const Eigen::VectorXd &t = pin::computeGeneralizedGravity(side->arm5, side->data5, side->q5[k]);
  for (int j = 0; j < 5; ++j) g[j] = t[j];
}

void pin_aba(int k, double ddq[5]) {
  const Eigen::VectorXd &a = pin::aba(side->arm5, side->data5, side->q5[k], side->v5[k], side->a5[k]);
  for (int j = 0; j < 5; ++j) ddq[j] = a[j];
}

void pin_regressor(int k, double Y[250]) {
  const auto &R = pin::computeJointTorqueRegressor(side->arm5, side->data5, side->q5[k], side->v5[k],
                                                   side->a5[k]);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 50; ++c) Y[50 * r + c] = R(r, c);
}

double pin_crba_batch(int calls) {
  Side &s = *side;
  double sink = 0;
  for (int i = 0; i < calls; ++i) sink += pin::crba(s.arm5, s.data5, s.q5[i & s.mask])(1, 3);
  return sink;
}

double pin_gravity_batch(int calls) {
  Side &s = *side;
  double sink = 0;
  for (int i = 0; i < calls; ++i) sink += pin::computeGeneralizedGravity(s.arm5, s.data5, s.q5[i & s.mask])[1];
  return sink;
}

double pin_aba_batch(int calls) {
  Side &s = *side;
  double sink = 0;
  for (int i = 0; i < calls; ++i)
    sink += pin::aba(s.arm5, s.data5, s.q5[i & s.mask], s.v5[i & s.mask], s.a5[i & s.mask])[2];
  return sink;
}

double pin_regressor_batch(int calls) {
  Side &s = *side;
  double sink = 0;
  for (int i = 0; i < calls; ++i)
    sink += pin::computeJointTorqueRegressor(s.arm5, s.data5, s.q5[i & s.mask], s.v5[i & s.mask],
                                             s.a5[i & s.mask])(1, 23);
  return sink;
}

const char *pin_build(void) {
#ifdef PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
  return "wheel library";
#else
  return "headers";
#endif
}

}  // extern "C"
