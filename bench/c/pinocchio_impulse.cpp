// The same impulse with Pinocchio's C++: crba + frame Jacobian + Cholesky, then the formula.
//
//   F_imp = (1 + e) speed / (n^T G I*^-1 G^T n + 1/M_c),  G = the contact frame's linear Jacobian rows
//
// Built by bench/bench_c.py with g++ against the headers and libraries of the `pin` wheel.
// Usage: pinocchio_impulse MODEL.bin FRAME POSTURES.bin OUT.bin ROUNDS VARIANT SPEED RESTITUTION INV_MASS N_1 .. N_m
//   MODEL.bin: a pinocchio::Model saved by Python's model.saveToBinary (the URDF as Pinocchio reads it)
//   VARIANT standard: crba, computeFrameJacobian (its own forward kinematics), cholesky::decompose / solve
//   VARIANT lean:     crba in the WORLD convention (it leaves data.J and the placements behind), then
//                     getFrameJacobian on them without recomputing, cholesky::decompose / solve
// Prints one JSON object: the best and the median round, in ns per evaluation.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

int main(int argc, char **argv) {
  if (argc < 12) {
    std::fprintf(stderr, "usage: %s MODEL.bin FRAME POSTURES.bin OUT.bin ROUNDS VARIANT SPEED E INV_MASS N_1..N_m\n", argv[0]);
    return 2;
  }
  pinocchio::Model model;
  model.loadFromBinary(argv[1]);
  pinocchio::Data data(model);
  const pinocchio::FrameIndex fid = model.getFrameId(argv[2]);
  if (fid >= static_cast<pinocchio::FrameIndex>(model.nframes)) return 3;
  std::ifstream in(argv[3], std::ios::binary | std::ios::ate);
  const std::streamsize bytes = in.tellg();
  in.seekg(0);
  const long nq = model.nq, count = static_cast<long>(bytes / static_cast<std::streamsize>(sizeof(double) * nq));
  std::vector<double> raw(static_cast<size_t>(count * nq));
  in.read(reinterpret_cast<char *>(raw.data()), static_cast<std::streamsize>(raw.size() * sizeof(double)));
  std::vector<Eigen::VectorXd> Q(static_cast<size_t>(count));
  for (long k = 0; k < count; ++k) Q[k] = Eigen::Map<Eigen::VectorXd>(raw.data() + k * nq, nq);
  const int rounds = std::atoi(argv[5]);
  const bool lean = std::string(argv[6]) == "lean";
  const double speed = std::atof(argv[7]), e = std::atof(argv[8]), inv_mass = std::atof(argv[9]);
  const int m = argc - 10;
  Eigen::VectorXd n(m);
  for (int i = 0; i < m; ++i) n[i] = std::atof(argv[10 + i]);
  pinocchio::Data::Matrix6x J = pinocchio::Data::Matrix6x::Zero(6, model.nv);
  Eigen::VectorXd w(model.nv), x(model.nv);
  std::vector<double> out(static_cast<size_t>(count)), times;
  for (int r = -3; r < rounds; ++r) {  // three warm-up rounds
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < count; ++k) {
      if (lean) {
        pinocchio::crba(model, data, Q[k], pinocchio::Convention::WORLD);
        pinocchio::getFrameJacobian(model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED, J);
      } else {
        pinocchio::crba(model, data, Q[k]);
        pinocchio::computeFrameJacobian(model, data, Q[k], fid, pinocchio::LOCAL_WORLD_ALIGNED, J);
      }
      w.noalias() = J.topRows(m).transpose() * n;  // G^T n
      pinocchio::cholesky::decompose(model, data);  // I* = U D U^T (crba filled the upper triangle)
      x = w;
      pinocchio::cholesky::solve(model, data, x);  // I*^-1 G^T n
      out[k] = (1.0 + e) * speed / (w.dot(x) + inv_mass);
    }
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (r >= 0) times.push_back(dt / static_cast<double>(count) * 1e9);
  }
  std::ofstream(argv[4], std::ios::binary).write(reinterpret_cast<const char *>(out.data()), static_cast<std::streamsize>(out.size() * sizeof(double)));
  std::sort(times.begin(), times.end());
  std::printf("{\"best_ns\": %.4f, \"median_ns\": %.4f, \"rounds\": %d, \"postures\": %ld}\n", times[0], times[times.size() / 2], rounds, count);
  return 0;
}
