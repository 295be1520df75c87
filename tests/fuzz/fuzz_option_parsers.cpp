// Fuzz harness (c): the option parsers as the bindings hand them to C++
// (docs/RELIABILITY.md): the name parsers of Simulation, FatigueParams and StrengthModel
// options (factors, integrator, model, curve + region, three_compartment, guard_activation,
// sex, strength curve), the strength table's CSV parser, and numeric options through
// validate() into the objects that use them (FatigueBank, FloatingAverage, StrengthModel's
// population and assignments, SimulationOptions). Names that parse must print back to
// themselves; accepted numbers must give finite results.
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/strength.hpp"
#include "halfjoint/strength_table.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using halfjoint::fuzz::finding;
using halfjoint::fuzz::number;

namespace {

// The name may be a real one with a twist, so that the parsers' accepting branches are hit.
std::string name(FuzzedDataProvider& in) {
  static const char* kKnown[] = {"continuous",
                                 "paper_literal",
                                 "exact",
                                 "paper_euler",
                                 "paper",
                                 "three_compartment",
                                 "manenica",
                                 "rohmert",
                                 "rohmert_ce",
                                 "frey_law",
                                 "general",
                                 "ankle",
                                 "trunk",
                                 "elbow",
                                 "hand",
                                 "grip",
                                 "knee",
                                 "shoulder",
                                 "inequality",
                                 "raise",
                                 "male",
                                 "female",
                                 "constant",
                                 "cosine",
                                 "chaffin_shoulder",
                                 "anderson",
                                 "ratio",
                                 "rakshit_elbow"};
  if (in.ConsumeBool()) return in.ConsumeRandomLengthString(24);
  std::string s = kKnown[in.ConsumeIntegralInRange<std::size_t>(0, std::size(kKnown) - 1)];
  switch (in.ConsumeIntegralInRange<int>(0, 3)) {
    case 0:
      return s;
    case 1:
      return s + in.ConsumeRandomLengthString(2);
    case 2:
      return s.empty() ? s : s.substr(0, s.size() - 1);
    default: {
      for (char& c : s) c = static_cast<char>(c & ~0x20);  // upper case
      return s;
    }
  }
}

void names(FuzzedDataProvider& in) {
  const std::string a = name(in), b = name(in);
  try {
    if (to_string(parse_factor_mode(a)) != a) finding("factors round trip");
  } catch (const Error&) {
  }
  try {
    if (to_string(parse_integrator(a)) != a) finding("integrator round trip");
  } catch (const Error&) {
  }
  try {
    if (to_string(parse_fatigue_model(a)) != a) finding("model round trip");
  } catch (const Error&) {
  }
  try {
    const EnduranceCurve c = parse_endurance_curve(a, b);
    const double mht = max_holding_time(c, number(in, 0.0, 3.0));
    // Eq. (1) at T > ~166 is below the smallest double and rounds to 0 s (its exact value,
    // rounded; the fatigue update then takes f to 1): finite and >= 0 is the promise.
    if (!(mht >= 0.0) || !std::isfinite(mht)) finding("max holding time negative or not finite");
  } catch (const Error&) {
  }
  try {
    three_compartment_params(a).validate();
  } catch (const Error&) {
  }
  try {
    parse_guard_activation(a);
  } catch (const Error&) {
  }
  try {
    if (to_string(parse_sex(a, "sex")) != a) finding("sex round trip");
  } catch (const Error&) {
  }
  try {
    parse_curve(a, "model");
  } catch (const Error&) {
  }
}

// FatigueParams from numbers, validated; if valid, a small bank and a few steps.
void fatigue_numbers(FuzzedDataProvider& in) {
  FatigueParams p;
  p.w_rest = number(in, 0.0, 200.0);
  p.w_load = number(in, 0.0, 50.0);
  p.bin_width = number(in, 0.0, 0.06);
  p.model = in.ConsumeBool() ? FatigueModelKind::Paper : FatigueModelKind::ThreeCompartment;
  p.three_compartment.F = number(in, 0.0, 0.1);
  p.three_compartment.R = number(in, 0.0, 0.01);
  p.three_compartment.r = number(in, 0.0, 30.0);
  p.three_compartment.LD = number(in, 0.0, 20.0);
  p.three_compartment.LR = number(in, 0.0, 20.0);
  p.three_compartment.max_substep = number(in, 0.0, 0.03);
  try {
    p.validate();
  } catch (const Error&) {
    return;
  }
  // Keep a unit's work small: the caps allow 2M samples, the fuzzer wants thousands of
  // runs per second.
  if (std::max(p.w_rest, p.w_load) / p.bin_width > 1e5) return;
  const std::size_t n = in.ConsumeIntegralInRange<std::size_t>(0, 4);
  try {
    FatigueBank bank(n, p);
    double torque[4], st0[4], strength[4], mdr[4], fatigue[4];
    FatigueOutputs out;
    out.strength = strength;
    out.mdr = mdr;
    out.fatigue = fatigue;
    for (int s = 0; s < 3; ++s) {
      for (std::size_t i = 0; i < n; ++i) {
        torque[i] = number(in, 0.0, 200.0);
        st0[i] = number(in, 0.0, 200.0);
      }
      try {
        bank.step(torque, st0, number(in, 0.0, 2.0), out);
      } catch (const Error&) {
        continue;
      }
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(strength[i]) || !std::isfinite(mdr[i])) finding("bank output");
        if (!(fatigue[i] >= 0.0 && fatigue[i] <= 1.0)) finding("bank fatigue outside [0, 1]");
      }
    }
    FloatingAverage avg(std::max(p.w_rest, p.w_load), p.bin_width);
    avg.append(number(in, 0.0, 2.0), number(in, 0.0, 2.0));
    if (!std::isfinite(avg.mean(p.w_load))) finding("floating average");
  } catch (const Error&) {
  }
}

void simulation_numbers(FuzzedDataProvider& in) {
  SimulationOptions o;
  double* fields[] = {&o.f_guard,
                      &o.beta,
                      &o.comfort_k,
                      &o.v_max,
                      &o.tolerance,
                      &o.ik.damping,
                      &o.ik.rank_tolerance,
                      &o.ik.comfort_gain,
                      &o.ik.comfort_max_step,
                      &o.max_step,
                      &o.max_position_error,
                      &o.max_orientation_error};
  const int edits = in.ConsumeIntegralInRange<int>(0, 4);
  for (int e = 0; e < edits; ++e) {
    *fields[in.ConsumeIntegralInRange<std::size_t>(0, std::size(fields) - 1)] = number(in);
  }
  o.max_iterations = in.ConsumeIntegralInRange<int>(-2, 4);
  try {
    o.validate();
    Simulation sim(halfjoint::test::make_arm(), std::nullopt, o);
    const SimulationFrame& f = sim.step(1.0 / 24, 1.0);
    halfjoint::fuzz::require_finite_output(f.angles, "angles under fuzzed options");
  } catch (const Error&) {
  }
}

void strength_numbers(FuzzedDataProvider& in) {
  const Skeleton sk = halfjoint::test::make_arm();
  StrengthModel sm(sk);
  Population pop;
  pop.sex = in.ConsumeBool() ? Sex::Male : Sex::Female;
  pop.percentile = number(in, 0.0, 100.0);
  pop.scale = number(in, 0.0, 3.0);
  if (in.ConsumeBool()) pop.body_mass = number(in, 0.0, 200.0);
  if (in.ConsumeBool()) pop.height = number(in, 0.0, 2.5);
  try {
    sm.set_population(pop);
  } catch (const Error&) {
  }
  StrengthAssignment a;
  a.action = name(in);
  a.proximal = in.ConsumeIntegralInRange<int>(-3, 3);
  a.distal = in.ConsumeIntegralInRange<int>(-3, 3);
  a.dof = in.ConsumeIntegralInRange<int>(-2, 2);
  a.sign = number(in);
  a.offset_deg = number(in, -360.0, 360.0);
  a.scale = number(in, 0.0, 3.0);
  if (in.ConsumeBool()) a.constant = number(in, 0.0, 300.0);
  try {
    sm.assign(in.ConsumeIntegralInRange<int>(-1, 4), a);
  } catch (const Error&) {
  }
  Workspace ws(sk);
  try {
    // Non-finite angles are refused (Error), as they should be.
    forward_kinematics(sk, Eigen::Vector2d(number(in, -3, 3), number(in, -3, 3)), ws);
  } catch (const Error&) {
    return;
  }
  double st0[4], st[4], mean[4];
  const double fatigue[4] = {0.0, 0.5, 1.0, 0.25};
  sm.evaluate(sk, ws, fatigue, st0, st, mean);
  for (int h = 0; h < 4; ++h) {
    if (!(st0[h] > 0.0 && std::isfinite(st0[h]))) finding("st0 not finite and > 0");
    if (!std::isfinite(st[h]) || !std::isfinite(mean[h])) finding("strength not finite");
  }
}

void strength_csv(FuzzedDataProvider& in) {
  // A real header (often) so that rows get parsed, then arbitrary lines.
  std::string text = in.ConsumeBool() ? "action,sex,model,p1,p2,p3,p4,source,assumed,base\n" : "";
  text += in.ConsumeRemainingBytesAsString();
  try {
    const StrengthTable t = StrengthTable::parse(text, "fuzz");
    (void)t.actions();
  } catch (const Error&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  switch (in.ConsumeIntegralInRange<int>(0, 4)) {
    case 0:
      names(in);
      break;
    case 1:
      fatigue_numbers(in);
      break;
    case 2:
      simulation_numbers(in);
      break;
    case 3:
      strength_numbers(in);
      break;
    default:
      strength_csv(in);
      break;
  }
  return 0;
}
