// A fixed amount of work per run, for instruction counts (valgrind --tool=callgrind) and
// exact before/after comparisons, where the timing benchmarks (bench_*.cpp) are too noisy:
//
//   halfjoint_count ik ITERATIONS FRAMES [DUMP]  the humanoid of bench_ik.cpp, FRAMES frames
//                                              of at most ITERATIONS IK steps, restored to its
//                                              start every 200 frames as the benchmark does
//   halfjoint_count solve ROUNDS [DUMP]         the solver alone on bench_ik.cpp's fixed
//                                              humanoid problems (humanoid_ik_problems(48)),
//                                              ROUNDS times over; the same inputs whatever
//                                              the solver's rounding
//   halfjoint_count fatigue FRAMES [DUMP]       a 200-half-joint bank, the torques of
//                                              bench_fatigue.cpp, after its 4000-frame warm-up
//   halfjoint_count simulate STEPS LOAD [DUMP]  simulate_half_joint, LOAD = constant (30 N m)
//                                              or alternating (30 / 2 N m every 100 s)
//
// Each prints a hash of every output value (equal hashes: bit-for-bit equal results) and,
// given DUMP, writes them as raw doubles for a tolerance comparison. Two runs with different
// FRAMES subtract to the cost of the frames between them (start-up cancels).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "../tests/native/test_support.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/simulation.hpp"

using namespace halfjoint;

namespace {

// Every output value, hashed (FNV-1a over the bytes) and optionally kept for the dump.
struct Digest {
  std::uint64_t hash = 1469598103934665603ull;
  std::vector<double> values;
  bool keep = false;
  void add(const double* v, std::size_t n) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(v);
    for (std::size_t i = 0; i < n * sizeof(double); ++i) {
      hash = (hash ^ bytes[i]) * 1099511628211ull;
    }
    if (keep) values.insert(values.end(), v, v + n);
  }
};

int usage() {
  std::fprintf(stderr,
               "usage: halfjoint_count ik ITERATIONS FRAMES [DUMP]\n"
               "       halfjoint_count solve ROUNDS [DUMP]\n"
               "       halfjoint_count fatigue FRAMES [DUMP]\n"
               "       halfjoint_count simulate STEPS constant|alternating [DUMP]\n");
  return 2;
}

void run_ik(int iterations, int frames, Digest& digest) {
  SimulationOptions o;
  o.max_iterations = iterations;
  o.tolerance = 1e-300;  // as bench_ik.cpp: every frame takes all its iterations
  test::Humanoid h = test::make_humanoid();
  Simulation sim = test::humanoid_reach_simulation(h, o);
  for (int i = 0; i < 10; ++i) sim.step(1.0 / 24, 1.0 / 24);
  const SimulationState start = sim.save_state();
  for (int k = 1; k <= frames; ++k) {
    if (k % 200 == 0) sim.restore_state(start);
    const SimulationFrame& f = sim.step(1.0 / 24, 1.0 / 24);
    digest.add(f.angles.data(), static_cast<std::size_t>(f.angles.size()));
    digest.add(f.fatigue.data(), f.fatigue.size());
  }
}

void run_solve(int rounds, Digest& digest) {
  std::vector<test::IkProblem> problems = test::humanoid_ik_problems(48);
  Eigen::VectorXd dq(problems[0].solver.dof_count());
  for (int r = 0; r < rounds; ++r) {
    for (test::IkProblem& p : problems) {
      p.solver.solve(p.lower, p.upper, PrioritizedIkOptions{}, dq);
      if (r == 0) digest.add(dq.data(), static_cast<std::size_t>(dq.size()));
    }
  }
}

// bench_fatigue.cpp's torques.
double varying_torque(std::size_t joint, std::size_t frame) {
  const double phase = 0.37 * static_cast<double>(joint) + 0.002 * static_cast<double>(frame);
  return 40.0 * std::max(0.0, std::sin(phase)) * (0.5 + 0.5 * std::cos(0.013 * frame));
}

void run_fatigue(int frames, Digest& digest) {
  constexpr std::size_t n = 200;
  FatigueBank bank(n, FatigueParams{});
  std::vector<double> st0(n, 60.0), torque(n);
  std::vector<double> fatigue(n), T(n), mht(n), Tbar(n), mdr(n), st(n);
  FatigueOutputs out;
  out.fatigue = fatigue.data();
  out.normalized_torque = T.data();
  out.mht = mht.data();
  out.mean_normalized_torque = Tbar.data();
  out.mdr = mdr.data();
  out.strength = st.data();
  for (std::size_t f = 0; f < 4000 + static_cast<std::size_t>(frames); ++f) {
    for (std::size_t j = 0; j < n; ++j) torque[j] = varying_torque(j, f % 512);
    bank.step(torque.data(), st0.data(), 1.0 / 24.0, out);
    if (f >= 4000) {
      digest.add(fatigue.data(), n);
      digest.add(Tbar.data(), n);
      digest.add(mdr.data(), n);
    }
  }
}

void run_simulate(std::size_t steps, bool alternating, Digest& digest) {
  std::vector<double> torque(steps, 30.0);
  const double dt = 1.0 / 24.0;
  if (alternating) {
    for (std::size_t i = 0; i < steps; ++i) {
      torque[i] = static_cast<std::int64_t>(static_cast<double>(i) * dt / 100.0) % 2 ? 2.0 : 30.0;
    }
  }
  const double st0 = 60.0;
  std::vector<double> fatigue(steps), Tbar(steps), mdr(steps);
  FatigueOutputs out;
  out.fatigue = fatigue.data();
  out.mean_normalized_torque = Tbar.data();
  out.mdr = mdr.data();
  simulate_half_joint(steps, torque.data(), &st0, 0, &dt, 0, FatigueParams{}, 0.0, out);
  digest.add(fatigue.data(), steps);
  digest.add(Tbar.data(), steps);
  digest.add(mdr.data(), steps);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) return usage();
  const std::string what = argv[1];
  Digest digest;
  const char* dump = nullptr;
  if (what == "ik" && argc >= 4) {
    dump = argc > 4 ? argv[4] : nullptr;
    digest.keep = dump != nullptr;
    run_ik(std::atoi(argv[2]), std::atoi(argv[3]), digest);
  } else if (what == "solve") {
    dump = argc > 3 ? argv[3] : nullptr;
    digest.keep = dump != nullptr;
    run_solve(std::atoi(argv[2]), digest);
  } else if (what == "fatigue") {
    dump = argc > 3 ? argv[3] : nullptr;
    digest.keep = dump != nullptr;
    run_fatigue(std::atoi(argv[2]), digest);
  } else if (what == "simulate" && argc >= 4) {
    const std::string load = argv[3];
    if (load != "constant" && load != "alternating") return usage();
    dump = argc > 4 ? argv[4] : nullptr;
    digest.keep = dump != nullptr;
    run_simulate(static_cast<std::size_t>(std::atol(argv[2])), load == "alternating", digest);
  } else {
    return usage();
  }
  std::printf("%016llx\n", static_cast<unsigned long long>(digest.hash));
  if (dump) {
    std::FILE* file = std::fopen(dump, "wb");
    if (!file) {
      std::perror(dump);
      return 1;
    }
    std::fwrite(digest.values.data(), sizeof(double), digest.values.size(), file);
    std::fclose(file);
  }
  return 0;
}
