// Three-compartment controller model (Xia & Frey-Law 2008) with the 3CC-r rest recovery
// factor (Looft et al. 2018), MODEL.md section 7; equations in shared/data/endurance.md.
#include "halfjoint/three_compartment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "halfjoint/errors.hpp"

namespace halfjoint {

namespace {

constexpr double kLooftRestFactor = 15.0;  // r of Looft et al. 2018
constexpr double kMaxAllowedSubstep = 0.02;
// Smallest substep: one step of kMaxStepSeconds then takes at most 3.6e7 substeps, and
// dt / max_substep can never overflow the substep counter (fuzz finding: a denormal
// max_substep made it inf, cast to long).
constexpr double kMinAllowedSubstep = 1e-4;
// Most substeps one call may take (a step of 1e5 s at the default 0.01 s).
constexpr double kMaxSubsteps = 1e7;
// Rates: published fits have F, R ~ 1e-3..1e-1 per s, r ~ 10..30, LD = LR = 10 (endurance.md);
// the caps keep every product of the Euler substep finite.
constexpr double kMaxRate = 1.0;        // F, R, 1/s
constexpr double kMaxRestFactor = 1e3;  // r
constexpr double kMaxGain = 1e3;        // LD, LR, 1/s

void require_positive(double value, const std::string& what) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw Error(what + " must be positive and finite, got " + std::to_string(value));
  }
}

struct NamedParams {
  const char* name;
  double F, R, r;
};

// endurance.md: Frey-Law, Looft & Heitsman 2012, Table 1 (F, R in 1/s), r from Looft 2018;
// then the Rakshit, Xiang & Yang 2021 per-direction 3CC-r fits (F / R / r).
constexpr NamedParams kParamTable[] = {
    {"general", 0.00970, 0.00091, kLooftRestFactor},
    {"ankle", 0.00589, 0.00058, kLooftRestFactor},
    {"trunk", 0.00755, 0.00075, kLooftRestFactor},
    {"elbow", 0.00912, 0.00094, kLooftRestFactor},
    {"grip", 0.00980, 0.00064, kLooftRestFactor},
    {"hand", 0.00980, 0.00064, kLooftRestFactor},
    {"knee", 0.01500, 0.00149, kLooftRestFactor},
    {"shoulder", 0.01820, 0.00168, kLooftRestFactor},
    {"rakshit_ankle", 0.01485, 0.00333, 9.31},
    {"rakshit_elbow", 0.01086, 0.00225, 4.93},
    {"rakshit_hand", 0.01227, 0.00134, 9.10},
    {"rakshit_knee", 0.00825, 0.00076, 14.85},
    {"rakshit_elbow_flexor_male", 0.01302, 0.00188, 8.99},
};

// One explicit Euler substep of endurance.md's ODEs. With LD h <= 0.2 the controller never
// overshoots TL nor draws more than MR, so the compartments stay in [0, 1].
void euler_substep(ThreeCompartmentState& s, double TL, double h, double R_eff,
                   const ThreeCompartmentParams& p) {
  const double C = three_compartment_controller(s, TL, p);
  const double dMA = C - p.F * s.MA;             // dMA/dt = C - F MA
  const double dMF = p.F * s.MA - R_eff * s.MF;  // dMF/dt = F MA - R MF
  s.MA = std::max(s.MA + h * dMA, 0.0);
  s.MF = std::clamp(s.MF + h * dMF, 0.0, 1.0);
  // dMR/dt = -C + R MF; taken from the conservation MA + MF + MR = 1 so round-off never
  // lets the pool drift.
  s.MR = std::max(1.0 - s.MA - s.MF, 0.0);
}

}  // namespace

void ThreeCompartmentParams::validate() const {
  require_positive(F, "three_compartment F");
  require_positive(R, "three_compartment R");
  require_positive(r, "three_compartment r");
  require_positive(LD, "three_compartment LD");
  require_positive(LR, "three_compartment LR");
  require_positive(max_substep, "three_compartment max_substep");
  if (max_substep > kMaxAllowedSubstep || max_substep < kMinAllowedSubstep) {
    throw Error("three_compartment max_substep must be in [0.0001, 0.02] s, got " +
                std::to_string(max_substep));
  }
  auto at_most = [](double v, double cap, const char* name) {
    if (v > cap) {
      throw Error(std::string("three_compartment ") + name + " must be <= " + std::to_string(cap) +
                  ", got " + std::to_string(v));
    }
  };
  at_most(F, kMaxRate, "F");
  at_most(R, kMaxRate, "R");
  at_most(r, kMaxRestFactor, "r");
  at_most(LD, kMaxGain, "LD");
  at_most(LR, kMaxGain, "LR");
  // Explicit Euler substeps (advance_three_compartment) are stable only while one substep
  // moves a compartment by less than it holds: h x (the largest rate) <= 1.
  const double fastest = std::max({LD, LR, F, r * R});
  if (max_substep * fastest > 1.0) {
    throw Error("three_compartment max_substep " + std::to_string(max_substep) +
                " s is too long for rates up to " + std::to_string(fastest) +
                " 1/s (Euler substeps need max_substep x rate <= 1)");
  }
}

ThreeCompartmentParams three_compartment_params(const std::string& name) {
  for (const NamedParams& row : kParamTable) {
    if (name == row.name) {
      ThreeCompartmentParams p;
      p.F = row.F;
      p.R = row.R;
      p.r = row.r;
      return p;
    }
  }
  std::string known;
  for (const NamedParams& row : kParamTable)
    known += std::string(known.empty() ? "" : ", ") + row.name;
  throw Error("three_compartment: unknown parameter set '" + name + "' (expected one of " + known +
              ")");
}

std::vector<std::string> three_compartment_param_names() {
  std::vector<std::string> names;
  for (const NamedParams& row : kParamTable) names.emplace_back(row.name);
  return names;
}

// endurance.md controller: C = LD (TL - MA) if MA < TL and MR > TL - MA;
// C = LD MR if MA < TL and MR <= TL - MA; C = LR (TL - MA) if MA >= TL.
double three_compartment_controller(const ThreeCompartmentState& s, double TL,
                                    const ThreeCompartmentParams& p) {
  if (s.MA >= TL) return p.LR * (TL - s.MA);
  if (s.MR > TL - s.MA) return p.LD * (TL - s.MA);
  return p.LD * s.MR;
}

void advance_three_compartment(ThreeCompartmentState& s, double TL, double dt,
                               const ThreeCompartmentParams& p) {
  // 3CC-r: during rest (TL = 0) the recovery rate R becomes r R (Looft et al. 2018).
  const double R_eff = TL <= 0.0 ? p.r * p.R : p.R;
  const double n = std::ceil(dt / p.max_substep);
  if (!(n <= kMaxSubsteps) || !(dt >= 0.0)) {
    throw Error("three_compartment: a step of " + std::to_string(dt) + " s at max_substep " +
                std::to_string(p.max_substep) + " s needs more than 1e7 substeps");
  }
  const double h = dt / n;
  for (long i = 0, count = static_cast<long>(n); i < count; ++i) euler_substep(s, TL, h, R_eff, p);
}

bool three_compartment_task_failure(const ThreeCompartmentState& s, double TL) {
  return s.MA + s.MR < TL;
}

double three_compartment_fatigue_level(const ThreeCompartmentState& s, double TL) {
  // f = MF / (1 - TL): 1 exactly when MF > 1 - TL, i.e. MA + MR < TL (task failure).
  if (three_compartment_task_failure(s, TL)) return 1.0;
  if (TL >= 1.0) return 0.0;  // TL = 1 without failure means MF = 0
  return std::clamp(s.MF / (1.0 - TL), 0.0, 1.0);
}

ThreeCompartmentState three_compartment_state_at_rest(double fatigue) {
  const double f = std::clamp(fatigue, 0.0, 1.0);
  return {0.0, f, 1.0 - f};
}

// endurance.md: ET = -ln(1 - R(1 - TL)/(F TL)) / R for a sustained hold (MA held at TL,
// MF(t) = (F TL / R)(1 - exp(-R t)), failure when MF = 1 - TL).
double three_compartment_endurance_time(double TL, const ThreeCompartmentParams& p) {
  if (TL >= 1.0) return 0.0;
  if (TL <= 0.0) return std::numeric_limits<double>::infinity();
  const double x = p.R * (1.0 - TL) / (p.F * TL);
  if (x >= 1.0) return std::numeric_limits<double>::infinity();
  return -std::log1p(-x) / p.R;
}

}  // namespace halfjoint
