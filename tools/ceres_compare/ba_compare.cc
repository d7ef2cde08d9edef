// Ceres' sparse Schur solver on the problem exported by `bench_lsq --export FILE`:
// the same collinearity model (R = R1(w) R2(p) R3(k), p = R^T (P - X),
// x = -c px/pz, y = -c py/pz, c = 150 mm, sigma 5 um) and the same priors on the
// projection centres. Autodiff, as in Ceres' own bundle adjuster. Prints the time per
// iteration. Written for syncal's benchmark; reads only the exported text file.
#include <ceres/ceres.h>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

struct Collinearity {
  double x, y;
  template <typename T>
  bool operator()(const T* eo, const T* pt, T* r) const {
    using std::cos;
    using std::sin;
    const T so = sin(eo[3]), co = cos(eo[3]);
    const T sp = sin(eo[4]), cp = cos(eo[4]);
    const T sk = sin(eo[5]), ck = cos(eo[5]);
    // R = R1(w) R2(p) R3(k)
    T R[9] = {cp * ck, -cp * sk, sp,
              co * sk + so * sp * ck, co * ck - so * sp * sk, -so * cp,
              so * sk - co * sp * ck, so * ck + co * sp * sk, co * cp};
    T d[3] = {pt[0] - eo[0], pt[1] - eo[1], pt[2] - eo[2]};
    T p[3];
    for (int i = 0; i < 3; ++i) p[i] = R[0 + i] * d[0] + R[3 + i] * d[1] + R[6 + i] * d[2];
    const double c = 150.0, s = 0.005;
    r[0] = (-c * p[0] / p[2] - x) / s;
    r[1] = (-c * p[1] / p[2] - y) / s;
    return true;
  }
};

struct Prior {
  double v[6], s[6];
  template <typename T>
  bool operator()(const T* eo, T* r) const {
    for (int i = 0; i < 6; ++i) r[i] = (eo[i] - v[i]) / s[i];
    return true;
  }
};

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: ba_compare PROBLEM.txt [ITERATIONS]\n";
    return 2;
  }
  int iters = argc > 2 ? std::atoi(argv[2]) : 3;
  std::ifstream in(argv[1]);
  std::vector<std::vector<double>> cams, pts;
  std::vector<std::vector<double>> priors;
  struct Obs { int c, p; double x, y; };
  std::vector<Obs> obs;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    char kind;
    ss >> kind;
    if (kind == 'C') {
      std::vector<double> v(12);
      for (auto& x : v) ss >> x;
      cams.push_back(std::vector<double>(v.begin(), v.begin() + 6));
      priors.push_back(std::vector<double>(v.begin() + 6, v.end()));
    } else if (kind == 'P') {
      std::vector<double> v(3);
      for (auto& x : v) ss >> x;
      pts.push_back(v);
    } else if (kind == 'O') {
      Obs o;
      ss >> o.c >> o.p >> o.x >> o.y;
      obs.push_back(o);
    }
  }
  ceres::Problem problem;
  for (size_t i = 0; i < cams.size(); ++i) {
    Prior* pr = new Prior;
    const double s[6] = {0.05, 0.05, 0.07, 1.0, 1.0, 1.0};
    for (int k = 0; k < 6; ++k) { pr->v[k] = priors[i][k]; pr->s[k] = s[k]; }
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Prior, 6, 6>(pr), nullptr, cams[i].data());
  }
  for (const auto& o : obs) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Collinearity, 2, 6, 3>(new Collinearity{o.x, o.y}),
                             nullptr, cams[o.c].data(), pts[o.p].data());
  }
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::SPARSE_SCHUR;
  opt.num_threads = 2;
  opt.max_num_iterations = iters;
  opt.function_tolerance = 0;
  opt.gradient_tolerance = 0;
  opt.parameter_tolerance = 0;
  opt.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(opt, &problem, &summary);
  double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("ceres %s: %zu cameras, %zu points, %zu image points\n", CERES_VERSION_STRING, cams.size(),
              pts.size(), obs.size());
  for (const auto& it : summary.iterations)
    std::printf("  iteration %d: cost %.6e, %.3f s (step solver %.3f s)\n", it.iteration, it.cost,
                it.iteration_time_in_seconds, it.step_solver_time_in_seconds);
  std::printf("total %.2f s: preprocessing %.2f s, minimizer %.2f s, %d iterations; linear solver %s, sparse library %s\n",
              total, summary.preprocessor_time_in_seconds, summary.minimizer_time_in_seconds,
              (int)summary.iterations.size() - 1, ceres::LinearSolverTypeToString(summary.linear_solver_type_used),
              ceres::SparseLinearAlgebraLibraryTypeToString(opt.sparse_linear_algebra_library_type));
  return 0;
}
