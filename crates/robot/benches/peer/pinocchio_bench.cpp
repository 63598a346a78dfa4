// Peer benchmark: Pinocchio (C++) timings for the robots kinesight benchmarks.
//
// Built and run by crates/robot/benches/peer/run.sh; see README.md next to this file.
//
// Three serial 6/7-DOF arms are built in code (no URDF):
//   * Staubli RX-90, Khalil-Kleinfinger modified DH (D3 = RL4 = 0.45 m), made-up inertias;
//   * Puma 560, standard DH and rigid-body inertias of Peter Corke's RTB-Python model;
//   * Franka Panda, RTB modified DH (Craig), flange Tz(0.107), tool Tz(0.103) Rz(-pi/4),
//     approximate inertias (masses / COMs after Gaz et al. 2019, diagonal inertia only).
// The models are checked against reference values first (exit code 1 if any is off by more
// than 1e-4); then each algorithm is timed on a pre-generated set of random states.
//
// Environment knobs: PEER_REPS (repetitions per measurement, default 7),
// PEER_TARGET_MS (target wall time of one repetition, default 100),
// PEER_MIN_CALLS (minimum calls per repetition, default 100000),
// PEER_FILTER (only time measurements whose name contains this substring),
// PEER_CSV (also write the results as CSV to this path).

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/regressor.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace pin = pinocchio;
using pin::SE3;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using VecX = Eigen::VectorXd;

// ---------------------------------------------------------------------------------------------
// Helpers

static SE3 rotX(double a) { return SE3(Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(), Vec3::Zero()); }
static SE3 rotZ(double a) { return SE3(Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(), Vec3::Zero()); }
static SE3 transX(double d) { return SE3(Mat3::Identity(), Vec3(d, 0, 0)); }
static SE3 transZ(double d) { return SE3(Mat3::Identity(), Vec3(0, 0, d)); }

static pin::Inertia inertia(double m, const Vec3 &com, double ixx, double iyy, double izz) {
  return pin::Inertia(m, com, Vec3(ixx, iyy, izz).asDiagonal().toDenseMatrix());
}

// Keep the compiler from proving a value dead (same idea as benchmark::DoNotOptimize).
template <class T> static inline void doNotOptimize(T const &value) {
  asm volatile("" : : "r,m"(value) : "memory");
}
static volatile double g_sink = 0.0;

struct Robot {
  std::string name;
  pin::Model model;
  pin::FrameIndex tool = 0;
  pin::FrameIndex lastBody = 0;

  // Revolute-z joint + its joint frame + a body frame carrying inertia Y (expressed in the body
  // frame, which sits at body_placement in the joint frame).
  pin::JointIndex addLink(pin::JointIndex parent, const SE3 &joint_placement, int j, const pin::Inertia &Y,
                          const SE3 &body_placement = SE3::Identity()) {
    const pin::JointIndex jid = model.addJoint(parent, pin::JointModelRZ(), joint_placement, "j" + std::to_string(j));
    const pin::FrameIndex jf = model.addJointFrame(jid, (int)lastBody);
    model.appendBodyToJoint(jid, Y, body_placement);
    lastBody = model.addBodyFrame("link" + std::to_string(j), jid, body_placement, (int)jf);
    return jid;
  }
  void addTool(pin::JointIndex joint, const SE3 &placement) {
    tool = model.addFrame(pin::Frame("tool", joint, lastBody, placement, pin::OP_FRAME));
  }
};

// ---------------------------------------------------------------------------------------------
// Models

// Khalil-Kleinfinger modified DH: joint j placement relative to joint j-1 frame is
// Rot(x, alpha_j) Trans(x, d_j) Rot(z, theta_offset_j) Trans(z, r_j), then a revolute joint about z.
static SE3 kkPlacement(double alpha, double d, double theta, double r) {
  return rotX(alpha) * transX(d) * rotZ(theta) * transZ(r);
}

static Robot buildRx90() {
  const double D3 = 0.45, RL4 = 0.45, pi = M_PI;
  struct Row { double alpha, d, r; };
  const Row dh[6] = {{0, 0, 0}, {pi / 2, 0, 0}, {0, D3, 0}, {-pi / 2, 0, RL4}, {pi / 2, 0, 0}, {-pi / 2, 0, 0}};
  // Made-up but positive-definite inertias (mass, COM in the joint frame, diagonal inertia at COM).
  const double mass[6] = {5.0, 4.5, 3.0, 2.0, 1.5, 1.0};
  const Vec3 com[6] = {Vec3(0, 0, -0.10), Vec3(0.20, 0, 0.05), Vec3(0.02, -0.03, 0.10),
                       Vec3(0, 0.01, -0.12), Vec3(0, 0.02, 0.01), Vec3(0, 0, 0.05)};
  const Vec3 rot[6] = {Vec3(0.05, 0.05, 0.03), Vec3(0.03, 0.10, 0.09), Vec3(0.04, 0.04, 0.01),
                       Vec3(0.02, 0.02, 0.005), Vec3(0.004, 0.003, 0.004), Vec3(0.001, 0.001, 0.0015)};
  Robot r;
  r.name = "rx90";
  r.model.name = "staubli_rx90";
  pin::JointIndex parent = 0;
  for (int j = 0; j < 6; ++j) {
    const SE3 placement = kkPlacement(dh[j].alpha, dh[j].d, 0.0, dh[j].r);
    parent = r.addLink(parent, placement, j + 1, inertia(mass[j], com[j], rot[j].x(), rot[j].y(), rot[j].z()));
  }
  // Tool frame = joint-6 frame (RX-90 has no tool offset in this table).
  r.addTool(parent, SE3::Identity());
  return r;
}

// Puma 560, standard DH (Corke, RTB-Python): T_j = Rz(q_j) [Tz(d_j) Tx(a_j) Rx(alpha_j)].
// Bracket B_j is the placement of joint j+1 in joint j's frame; B_6 is the tool frame.
// Inertial data are given in DH link frame j = joint frame j * B_j.
static SE3 dhBracket(double d, double a, double alpha) { return transZ(d) * transX(a) * rotX(alpha); }

static Robot buildPuma560() {
  const double pi = M_PI;
  struct Row { double d, a, alpha; };
  const Row dh[6] = {{0.67183, 0, pi / 2}, {0, 0.4318, 0}, {0.15005, 0.0203, -pi / 2},
                     {0.4318, 0, pi / 2},   {0, 0, -pi / 2},  {0, 0, 0}};
  const double mass[6] = {0, 17.4, 4.8, 0.82, 0.34, 0.09};
  const Vec3 com[6] = {Vec3(0, 0, 0), Vec3(-0.3638, 0.006, 0.2275), Vec3(-0.0203, -0.0141, 0.070),
                       Vec3(0, 0.019, 0), Vec3(0, 0, 0), Vec3(0, 0, 0.032)};
  const Vec3 rot[6] = {Vec3(0, 0.35, 0), Vec3(0.13, 0.524, 0.539), Vec3(0.066, 0.086, 0.0125),
                       Vec3(1.8e-3, 1.3e-3, 1.8e-3), Vec3(0.3e-3, 0.4e-3, 0.3e-3), Vec3(0.15e-3, 0.15e-3, 0.04e-3)};
  Robot r;
  r.name = "puma560";
  r.model.name = "puma560";
  pin::JointIndex parent = 0;
  SE3 placement = SE3::Identity();
  for (int j = 0; j < 6; ++j) {
    const SE3 bracket = dhBracket(dh[j].d, dh[j].a, dh[j].alpha);
    // appendBodyToJoint adds bracket.act(Y): inertia given in the DH link frame -> joint frame.
    parent = r.addLink(parent, placement, j + 1, inertia(mass[j], com[j], rot[j].x(), rot[j].y(), rot[j].z()),
                       bracket);
    placement = bracket;
  }
  r.addTool(parent, placement);  // last bracket B_6
  r.model.gravity.linear(Vec3(0, 0, -9.81));
  return r;
}

// Franka Panda, RTB modified DH (Craig): joint j placement = Rx(alpha_j) Tx(a_j) Tz(d_j), joint RZ.
static Robot buildPanda() {
  const double pi = M_PI;
  struct Row { double a, d, alpha; };
  const Row dh[7] = {{0, 0.333, 0},          {0, 0, -pi / 2},      {0, 0.316, pi / 2}, {0.0825, 0, pi / 2},
                     {-0.0825, 0.384, -pi / 2}, {0, 0, pi / 2},     {0.088, 0, pi / 2}};
  // Approximate (plausible) inertial data in the MDH link frames: masses and COMs after
  // Gaz et al. (RA-L 2019), diagonal rotational inertia only.
  const double mass[7] = {4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522};
  const Vec3 com[7] = {Vec3(3.875e-3, 2.081e-3, -0.1750),     Vec3(-3.141e-3, -2.872e-2, 3.495e-3),
                       Vec3(2.7518e-2, 3.9252e-2, -6.6502e-2), Vec3(-5.317e-2, 1.04419e-1, 2.7454e-2),
                       Vec3(-1.1953e-2, 4.1065e-2, -3.8437e-2), Vec3(6.0149e-2, -1.4117e-2, -1.0517e-2),
                       Vec3(1.0517e-2, -4.252e-3, 6.1597e-2)};
  const Vec3 rot[7] = {Vec3(7.0337e-1, 7.0661e-1, 9.1170e-3), Vec3(7.9620e-3, 2.8110e-2, 2.5995e-2),
                       Vec3(3.7242e-2, 3.6155e-2, 1.0830e-2), Vec3(2.5853e-2, 1.9552e-2, 2.8323e-2),
                       Vec3(3.5549e-2, 2.9474e-2, 8.6270e-3), Vec3(1.9640e-3, 4.3540e-3, 5.4330e-3),
                       Vec3(1.2516e-2, 1.0027e-2, 4.8150e-3)};
  Robot r;
  r.name = "panda";
  r.model.name = "panda";
  pin::JointIndex parent = 0;
  for (int j = 0; j < 7; ++j) {
    const SE3 placement = kkPlacement(dh[j].alpha, dh[j].a, 0.0, dh[j].d);
    parent = r.addLink(parent, placement, j + 1, inertia(mass[j], com[j], rot[j].x(), rot[j].y(), rot[j].z()));
  }
  const SE3 flange = transZ(0.107);
  r.lastBody = r.model.addFrame(pin::Frame("flange", parent, r.lastBody, flange, pin::OP_FRAME));
  r.addTool(parent, flange * transZ(0.103) * rotZ(-pi / 4));
  return r;
}

// ---------------------------------------------------------------------------------------------
// Correctness checks

static int g_failures = 0;

static void check(const std::string &what, const Eigen::MatrixXd &got, const Eigen::MatrixXd &want, double tol = 1e-4) {
  const double err = (got - want).cwiseAbs().maxCoeff();
  const bool ok = err <= tol;
  if (!ok) ++g_failures;
  Eigen::IOFormat fmt(10, Eigen::DontAlignCols, ", ", "; ", "", "", "[", "]");
  std::printf("check %-44s %s  max|err| = %.3e\n", what.c_str(), ok ? "OK  " : "FAIL", err);
  std::printf("    got  %s\n", [&] { std::stringstream s; s << got.format(fmt); return s.str(); }().c_str());
  if (!ok) std::printf("    want %s\n", [&] { std::stringstream s; s << want.format(fmt); return s.str(); }().c_str());
}

static void runChecks(Robot &rx90, Robot &puma, Robot &panda) {
  std::printf("== correctness checks (tolerance 1e-4) ==\n");
  {
    pin::Data data(puma.model);
    VecX qn(6);
    qn << 0, M_PI / 4, M_PI, 0, M_PI / 4, 0;
    pin::forwardKinematics(puma.model, data, qn);
    pin::updateFramePlacement(puma.model, data, puma.tool);
    const SE3 &T = data.oMf[puma.tool];
    check("puma560 fk(qn) tool position", T.translation().transpose(), Vec3(0.5963, -0.1501, 0.6575).transpose());
    Mat3 R;
    R << 0, 0, 1, 0, 1, 0, -1, 0, 0;
    check("puma560 fk(qn) tool rotation", T.rotation(), R);
    VecX zero = VecX::Zero(6);
    pin::rnea(puma.model, data, qn, zero, zero);
    VecX g(6);
    g << 0, 31.6399, 6.0351, 0, 0.0283, 0;
    check("puma560 rnea(qn,0,0) = gravload", data.tau.transpose(), g.transpose());
  }
  {
    pin::Data data(rx90.model);
    VecX q(6);
    q << 0.1, -0.5, 0.8, 0.3, 0.6, -0.2;
    pin::forwardKinematics(rx90.model, data, q);
    check("rx90 fk joint-6 translation", data.oMi[6].translation().transpose(),
          Vec3(0.2606195106, 0.0261491731, 0.2141599277).transpose());
  }
  {
    pin::Data data(panda.model);
    VecX q(7);
    q << 1.4, 0.2, 1.8, 0.7, 0.1, 3.1, 2.9;
    pin::forwardKinematics(panda.model, data, q);
    pin::updateFramePlacement(panda.model, data, panda.tool);
    check("panda fk tool position", data.oMf[panda.tool].translation().transpose(),
          Vec3(0.44682295, 0.16168396, 0.96798113).transpose());
  }
  // Internal consistency: aba inverts rnea, computeMinverse inverts crba, on random states.
  for (Robot *r : {&rx90, &puma, &panda}) {
    const pin::Model &m = r->model;
    pin::Data data(m);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    VecX q(m.nq), v(m.nv), a(m.nv);
    for (int i = 0; i < m.nq; ++i) q[i] = M_PI * u(rng);
    for (int i = 0; i < m.nv; ++i) { v[i] = u(rng); a[i] = u(rng); }
    const VecX tau = pin::rnea(m, data, q, v, a);
    const VecX a2 = pin::aba(m, data, q, v, tau);
    check(r->name + " aba(rnea(a)) = a", a2.transpose(), a.transpose(), 1e-8);
    Eigen::MatrixXd M = pin::crba(m, data, q);
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    Eigen::MatrixXd Minv = pin::computeMinverse(m, data, q);
    Minv.triangularView<Eigen::StrictlyLower>() = Minv.transpose().triangularView<Eigen::StrictlyLower>();
    check(r->name + " M * Minv = I", M * Minv, Eigen::MatrixXd::Identity(m.nv, m.nv), 1e-8);
    // Tool Jacobian (LOCAL_WORLD_ALIGNED): both code paths agree, and the linear rows match a
    // central finite difference of the tool position.
    pin::Data::Matrix6x J1 = pin::Data::Matrix6x::Zero(6, m.nv), J2 = J1;
    pin::computeJointJacobians(m, data, q);
    pin::getFrameJacobian(m, data, r->tool, pin::LOCAL_WORLD_ALIGNED, J1);
    pin::computeFrameJacobian(m, data, q, r->tool, pin::LOCAL_WORLD_ALIGNED, J2);
    check(r->name + " getFrameJacobian = computeFrameJacobian", J1, J2, 1e-12);
    Eigen::MatrixXd Jfd(3, m.nv);
    const double h = 1e-6;
    for (int k = 0; k < m.nv; ++k) {
      VecX qp = q, qm = q;
      qp[k] += h;
      qm[k] -= h;
      pin::framesForwardKinematics(m, data, qp);
      const Vec3 pp = data.oMf[r->tool].translation();
      pin::framesForwardKinematics(m, data, qm);
      Jfd.col(k) = (pp - data.oMf[r->tool].translation()) / (2 * h);
    }
    check(r->name + " tool J_lin(LWA) = finite diff", Eigen::MatrixXd(J1.topRows<3>()), Jfd, 1e-6);
  }
}

// ---------------------------------------------------------------------------------------------
// Timing

static long envLong(const char *name, long dflt) {
  const char *s = std::getenv(name);
  return (s && *s) ? std::atol(s) : dflt;
}

struct Result { std::string name; double median, min, max; long calls; };

static std::vector<Result> g_results;

static void timeIt(const std::string &name, const std::function<void(std::size_t)> &step) {
  static const long reps = std::max(1L, envLong("PEER_REPS", 7));
  static const double target_ns = 1e6 * (double)envLong("PEER_TARGET_MS", 100);
  static const long min_calls = std::max(1L, envLong("PEER_MIN_CALLS", 100000));
  static const char *filter = std::getenv("PEER_FILTER");
  if (filter && *filter && name.find(filter) == std::string::npos) return;
  using clock = std::chrono::steady_clock;
  auto run = [&](long n) {
    const auto t0 = clock::now();
    for (long i = 0; i < n; ++i) step((std::size_t)i);
    return (double)std::chrono::duration_cast<std::chrono::nanoseconds>(clock::now() - t0).count();
  };
  // Warm-up + calibration: pick n so that one repetition lasts about PEER_TARGET_MS.
  const long probe = 2000;
  const double per_call = run(probe) / probe;
  const long n = std::max(min_calls, (long)(target_ns / std::max(per_call, 1.0)));
  std::vector<double> ns(reps);
  for (long r = 0; r < reps; ++r) ns[r] = run(n) / (double)n;
  std::sort(ns.begin(), ns.end());
  const double median = (reps % 2) ? ns[reps / 2] : 0.5 * (ns[reps / 2 - 1] + ns[reps / 2]);
  g_results.push_back({name, median, ns.front(), ns.back(), n});
  std::printf("%-48s %10.1f %10.1f %10.1f %9ld\n", name.c_str(), median, ns.front(), ns.back(), n);
  std::fflush(stdout);
}

static void benchRobot(const Robot &r) {
  const pin::Model &m = r.model;
  pin::Data data(m);
  const std::size_t N = 1000;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<VecX> Q(N, VecX(m.nq)), V(N, VecX(m.nv)), A(N, VecX(m.nv)), T(N, VecX(m.nv));
  for (std::size_t k = 0; k < N; ++k) {
    for (int i = 0; i < m.nq; ++i) Q[k][i] = M_PI * u(rng);  // q in [-pi, pi]
    for (int i = 0; i < m.nv; ++i) {
      V[k][i] = 2.0 * u(rng);   // qd in [-2, 2] rad/s
      A[k][i] = 5.0 * u(rng);   // qdd in [-5, 5] rad/s^2
      T[k][i] = 20.0 * u(rng);  // tau in [-20, 20] N m
    }
  }
  pin::Data::Matrix6x J = pin::Data::Matrix6x::Zero(6, m.nv);
  const pin::FrameIndex tool = r.tool;
  const pin::JointIndex last = (pin::JointIndex)(m.njoints - 1);
  const std::string p = r.name + "/";
#define IDX (i % N)
  timeIt(p + "forwardKinematics(q)", [&](std::size_t i) {
    pin::forwardKinematics(m, data, Q[IDX]);
    doNotOptimize(data.oMi[last]);
    g_sink = data.oMi[last].translation()[0];
  });
  timeIt(p + "forwardKinematics+updateFramePlacement", [&](std::size_t i) {
    pin::forwardKinematics(m, data, Q[IDX]);
    const SE3 &T_ = pin::updateFramePlacement(m, data, tool);
    doNotOptimize(T_);
    g_sink = T_.translation()[0];
  });
  timeIt(p + "computeJointJacobians+getFrameJacobian", [&](std::size_t i) {
    pin::computeJointJacobians(m, data, Q[IDX]);
    pin::getFrameJacobian(m, data, tool, pin::LOCAL_WORLD_ALIGNED, J);
    doNotOptimize(J);
    g_sink = J(0, 0);
  });
  timeIt(p + "computeJointJacobians", [&](std::size_t i) {
    pin::computeJointJacobians(m, data, Q[IDX]);
    doNotOptimize(data.J);
    g_sink = data.J(0, 0);
  });
  timeIt(p + "computeFrameJacobian(tool,LWA)", [&](std::size_t i) {
    pin::computeFrameJacobian(m, data, Q[IDX], tool, pin::LOCAL_WORLD_ALIGNED, J);
    doNotOptimize(J);
    g_sink = J(0, 0);
  });
  timeIt(p + "rnea(q,v,a)", [&](std::size_t i) {
    const VecX &tau = pin::rnea(m, data, Q[IDX], V[IDX], A[IDX]);
    doNotOptimize(tau);
    g_sink = tau[0];
  });
  timeIt(p + "crba(q) [upper triangle]", [&](std::size_t i) {
    const auto &M = pin::crba(m, data, Q[IDX]);
    doNotOptimize(M);
    g_sink = M(0, 0);
  });
  timeIt(p + "crba(q)+symmetrize", [&](std::size_t i) {
    pin::crba(m, data, Q[IDX]);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
    doNotOptimize(data.M);
    g_sink = data.M(m.nv - 1, 0);
  });
  timeIt(p + "aba(q,v,tau)", [&](std::size_t i) {
    const VecX &ddq = pin::aba(m, data, Q[IDX], V[IDX], T[IDX]);
    doNotOptimize(ddq);
    g_sink = ddq[0];
  });
  timeIt(p + "computeMinverse(q) [upper triangle]", [&](std::size_t i) {
    const auto &Minv = pin::computeMinverse(m, data, Q[IDX]);
    doNotOptimize(Minv);
    g_sink = Minv(0, 0);
  });
  timeIt(p + "nonLinearEffects(q,v)", [&](std::size_t i) {
    const VecX &nle = pin::nonLinearEffects(m, data, Q[IDX], V[IDX]);
    doNotOptimize(nle);
    g_sink = nle[0];
  });
  timeIt(p + "computeGeneralizedGravity(q)", [&](std::size_t i) {
    const VecX &g = pin::computeGeneralizedGravity(m, data, Q[IDX]);
    doNotOptimize(g);
    g_sink = g[0];
  });
  timeIt(p + "computeJointTorqueRegressor(q,v,a)", [&](std::size_t i) {
    const auto &Y = pin::computeJointTorqueRegressor(m, data, Q[IDX], V[IDX], A[IDX]);
    doNotOptimize(Y);
    g_sink = Y(0, Y.cols() - 1);
  });
#undef IDX
}

int main() {
  Robot rx90 = buildRx90(), puma = buildPuma560(), panda = buildPanda();
  std::printf("pinocchio %s, eigen %d.%d.%d, %s\n", PINOCCHIO_VERSION, EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION,
              EIGEN_MINOR_VERSION, __VERSION__);
  runChecks(rx90, puma, panda);
  if (g_failures) {
    std::printf("%d check(s) FAILED; not timing.\n", g_failures);
    return 1;
  }
  std::printf("\n== timings: ns per call over 1000 random states; median / min / max of %ld reps ==\n",
              std::max(1L, envLong("PEER_REPS", 7)));
  std::printf("%-48s %10s %10s %10s %9s\n", "name", "ns_per_call", "min", "max", "calls/rep");
  for (const Robot *r : {&rx90, &puma, &panda}) benchRobot(*r);
  if (const char *csv = std::getenv("PEER_CSV")) {
    if (FILE *f = std::fopen(csv, "w")) {
      std::fprintf(f, "name,ns_per_call_median,ns_min,ns_max,calls_per_rep\n");
      for (const Result &r : g_results)
        std::fprintf(f, "\"%s\",%.1f,%.1f,%.1f,%ld\n", r.name.c_str(), r.median, r.min, r.max, r.calls);
      std::fclose(f);
    }
  }
  return 0;
}
