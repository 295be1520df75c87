// The option table of simulation_options.hpp and what reads it.
#include "simulation_options.hpp"

#include <pybind11/stl.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "halfjoint/endurance.hpp"
#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/three_compartment.hpp"

namespace halfjoint::python {
namespace {

using Choices = std::vector<std::pair<std::string, std::string>>;

// Options in the making: the core's options plus the names that are resolved together
// at the end (the endurance curve needs its region; three_compartment names a table).
struct Draft {
  SimulationOptions options;
  std::string curve = to_string(FatigueParams{}.curve.kind);
  std::string region = to_string(FatigueParams{}.curve.region);
  std::string three_compartment = "general";  // the table ThreeCompartmentParams{} holds
};

enum class Kind { Number, Integer, Flag, Choice };
const char* kind_name(Kind k) {
  switch (k) {
    case Kind::Number:
      return "number";
    case Kind::Integer:
      return "integer";
    case Kind::Flag:
      return "flag";
    case Kind::Choice:
      return "choice";
  }
  return "unknown";
}

double number(const char* key, const py::handle& v) {
  if (py::isinstance<py::str>(v)) throw Error(std::string(key) + ": expected a number");
  try {
    return v.cast<double>();
  } catch (const py::cast_error&) {
    throw Error(std::string(key) + ": expected a number");
  }
}
int integer(const char* key, const py::handle& v) {
  try {
    return v.cast<int>();
  } catch (const py::cast_error&) {
    throw Error(std::string(key) + ": expected an integer");
  }
}
bool flag(const char* key, const py::handle& v) {
  try {
    return v.cast<bool>();
  } catch (const py::cast_error&) {
    throw Error(std::string(key) + ": expected True or False");
  }
}
std::string text(const char* key, const py::handle& v) {
  if (!py::isinstance<py::str>(v)) throw Error(std::string(key) + ": expected a string");
  return v.cast<std::string>();
}

Choices three_compartment_choices() {
  Choices out;
  for (const std::string& name : three_compartment_param_names()) {
    out.emplace_back(name, "Frey-Law 2012 / Rakshit 2021 table");
  }
  return out;
}

// One row per option. `set` stores a Python value into the draft (checks its type, not
// its range: validate() does that with the same Range); `get` reads it back for listings.
struct OptionSpec {
  const char* name;
  Kind kind;
  bool fatigue;  // also a key of set_half_joint_fatigue / half_joint_fatigue
  Range range;   // Number, Integer
  Choices (*choices)();
  const char* doc;
  void (*set)(Draft&, const py::handle&);
  py::object (*get)(const Draft&);
};

Choices no_choices() { return {}; }
Choices factor_choices() { return enum_listing(kFactorModeNames); }
Choices integrator_choices() { return enum_listing(kIntegratorNames); }
Choices model_choices() { return enum_listing(kFatigueModelNames); }
Choices curve_choices() { return enum_listing(kEnduranceCurveNames); }
Choices region_choices() { return enum_listing(kBodyRegionNames); }
Choices guard_choices() { return enum_listing(kGuardActivationNames); }
Choices support_split_choices() {
  Choices out;
  for (const SupportSplitEntry& row : kSupportSplits) out.emplace_back(row.name, row.doc);
  return out;
}

// The setters and getters are captureless lambdas: each is one assignment.
const OptionSpec kOptions[] = {
    {"factors",
     Kind::Choice,
     true,
     {},
     factor_choices,
     "fatigue and recovery factors (MODEL.md 4.3, 4.4)",
     [](Draft& d, const py::handle& v) {
       d.options.fatigue.factors = parse_factor_mode(text("factors", v));
     },
     [](const Draft& d) -> py::object { return py::str(to_string(d.options.fatigue.factors)); }},
    {"integrator",
     Kind::Choice,
     true,
     {},
     integrator_choices,
     "fatigue update over a step (MODEL.md 4.7)",
     [](Draft& d, const py::handle& v) {
       d.options.fatigue.integrator = parse_integrator(text("integrator", v));
     },
     [](const Draft& d) -> py::object { return py::str(to_string(d.options.fatigue.integrator)); }},
    {"model",
     Kind::Choice,
     true,
     {},
     model_choices,
     "fatigue model (MODEL.md 4, 7)",
     [](Draft& d, const py::handle& v) {
       d.options.fatigue.model = parse_fatigue_model(text("model", v));
     },
     [](const Draft& d) -> py::object { return py::str(to_string(d.options.fatigue.model)); }},
    {"w_rest", Kind::Number, true, kWindowRange, no_choices,
     "floating-average window at rest, s (MODEL.md 4.5)",
     [](Draft& d, const py::handle& v) { d.options.fatigue.w_rest = number("w_rest", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.fatigue.w_rest); }},
    {"w_load", Kind::Number, true, kWindowRange, no_choices,
     "floating-average window from T >= 0.15 on, s (MODEL.md 4.5)",
     [](Draft& d, const py::handle& v) { d.options.fatigue.w_load = number("w_load", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.fatigue.w_load); }},
    {"bin_width", Kind::Number, true, kBinWidthRange, no_choices,
     "resolution of the torque history, s (MODEL.md 4.5)",
     [](Draft& d, const py::handle& v) { d.options.fatigue.bin_width = number("bin_width", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.fatigue.bin_width); }},
    {"curve",
     Kind::Choice,
     true,
     {},
     curve_choices,
     "maximum holding time curve (MODEL.md 4.2, 7)",
     [](Draft& d, const py::handle& v) { d.curve = text("curve", v); },
     [](const Draft& d) -> py::object { return py::str(d.curve); }},
    {"region",
     Kind::Choice,
     true,
     {},
     region_choices,
     "body region of the Frey-Law curve and three-compartment table (MODEL.md 7)",
     [](Draft& d, const py::handle& v) { d.region = text("region", v); },
     [](const Draft& d) -> py::object { return py::str(d.region); }},
    {"three_compartment",
     Kind::Choice,
     true,
     {},
     three_compartment_choices,
     "three-compartment parameter table F, R, r (MODEL.md 7)",
     [](Draft& d, const py::handle& v) { d.three_compartment = text("three_compartment", v); },
     [](const Draft& d) -> py::object { return py::str(d.three_compartment); }},
    {"f_guard", Kind::Number, false, kFatigueGuardRange, no_choices,
     "fatigue level from which a guard row relieves a half-joint (MODEL.md 5.2)",
     [](Draft& d, const py::handle& v) { d.options.f_guard = number("f_guard", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.f_guard); }},
    {"beta", Kind::Number, false, kNonNegative, no_choices, "gain of the guard rows (MODEL.md 5.2)",
     [](Draft& d, const py::handle& v) { d.options.beta = number("beta", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.beta); }},
    {"comfort_k", Kind::Number, false, kNonNegative, no_choices,
     "fatigue weight k of the comfort cost (MODEL.md 5.4)",
     [](Draft& d, const py::handle& v) { d.options.comfort_k = number("comfort_k", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.comfort_k); }},
    {"v_max", Kind::Number, false, kPositive, no_choices,
     "largest joint speed, rad per second of animation time (MODEL.md 5)",
     [](Draft& d, const py::handle& v) { d.options.v_max = number("v_max", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.v_max); }},
    {"guards",
     Kind::Flag,
     false,
     {},
     no_choices,
     "fatigue guards on (MODEL.md 5.2)",
     [](Draft& d, const py::handle& v) { d.options.guards = flag("guards", v); },
     [](const Draft& d) -> py::object { return py::bool_(d.options.guards); }},
    {"comfort",
     Kind::Flag,
     false,
     {},
     no_choices,
     "comfort term on (MODEL.md 5.4)",
     [](Draft& d, const py::handle& v) { d.options.comfort = flag("comfort", v); },
     [](const Draft& d) -> py::object { return py::bool_(d.options.comfort); }},
    {"guard_activation",
     Kind::Choice,
     false,
     {},
     guard_choices,
     "when a guard row enters the solve (MODEL.md 5.2)",
     [](Draft& d, const py::handle& v) {
       d.options.guard_activation = parse_guard_activation(text("guard_activation", v));
     },
     [](const Draft& d) -> py::object { return py::str(to_string(d.options.guard_activation)); }},
    {"support_split",
     Kind::Choice,
     false,
     {},
     support_split_choices,
     "where the split point t of two supports comes from (MODEL.md 2)",
     [](Draft& d, const py::handle& v) {
       d.options.support_split = parse_support_split(text("support_split", v));
     },
     [](const Draft& d) -> py::object {
       return py::str(support_split_name(d.options.support_split));
     }},
    {"max_iterations", Kind::Integer, false, kIterationRange, no_choices,
     "linearized IK steps per frame (MODEL.md 5)",
     [](Draft& d, const py::handle& v) { d.options.max_iterations = integer("max_iterations", v); },
     [](const Draft& d) -> py::object { return py::int_(d.options.max_iterations); }},
    {"tolerance", Kind::Number, false, kPositive, no_choices,
     "rad: a frame stops once no dof moves more (MODEL.md 5)",
     [](Draft& d, const py::handle& v) { d.options.tolerance = number("tolerance", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.tolerance); }},
    {"damping", Kind::Number, false, kNonNegative, no_choices,
     "lambda of the damped least-squares step (MODEL.md 5)",
     [](Draft& d, const py::handle& v) { d.options.ik.damping = number("damping", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.ik.damping); }},
    {"rank_tolerance", Kind::Number, false, kPositive, no_choices,
     "singular values below this x |J D| are rank loss (MODEL.md 5)",
     [](Draft& d, const py::handle& v) {
       d.options.ik.rank_tolerance = number("rank_tolerance", v);
     },
     [](const Draft& d) -> py::object { return py::float_(d.options.ik.rank_tolerance); }},
    {"comfort_gain", Kind::Number, false, kComfortGainRange, no_choices,
     "share of the optimal comfort step taken (MODEL.md 5.4)",
     [](Draft& d, const py::handle& v) { d.options.ik.comfort_gain = number("comfort_gain", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.ik.comfort_gain); }},
    {"comfort_max_step", Kind::Number, false, kPositive, no_choices,
     "largest comfort step per dof, rad (MODEL.md 5.4)",
     [](Draft& d, const py::handle& v) {
       d.options.ik.comfort_max_step = number("comfort_max_step", v);
     },
     [](const Draft& d) -> py::object { return py::float_(d.options.ik.comfort_max_step); }},
    {"max_step", Kind::Number, false, kPositive, no_choices,
     "largest change of any dof in one IK step, rad (MODEL.md 5)",
     [](Draft& d, const py::handle& v) { d.options.max_step = number("max_step", v); },
     [](const Draft& d) -> py::object { return py::float_(d.options.max_step); }},
    {"max_position_error", Kind::Number, false, kPositive, no_choices,
     "position error fed to one IK step at most, m (MODEL.md 5.3)",
     [](Draft& d, const py::handle& v) {
       d.options.max_position_error = number("max_position_error", v);
     },
     [](const Draft& d) -> py::object { return py::float_(d.options.max_position_error); }},
    {"max_orientation_error", Kind::Number, false, kPositive, no_choices,
     "orientation error fed to one IK step at most, rad (MODEL.md 5.3)",
     [](Draft& d, const py::handle& v) {
       d.options.max_orientation_error = number("max_orientation_error", v);
     },
     [](const Draft& d) -> py::object { return py::float_(d.options.max_orientation_error); }},
};

const OptionSpec* find_option(const std::string& key) {
  for (const OptionSpec& spec : kOptions) {
    if (key == spec.name) return &spec;
  }
  return nullptr;
}

std::string option_names(bool fatigue_only) {
  std::string s;
  for (const OptionSpec& spec : kOptions) {
    if (fatigue_only && !spec.fatigue) continue;
    s += std::string(s.empty() ? "" : ", ") + spec.name;
  }
  return s;
}

// Three-compartment parameters given as dict(F=, R=, r=, LD=, LR=).
void set_three_compartment_dict(ThreeCompartmentParams& p, const py::dict& values) {
  for (const auto& kv : values) {
    const std::string k = kv.first.cast<std::string>();
    const double x = number(("three_compartment." + k).c_str(), kv.second);
    if (k == "F") {
      p.F = x;
    } else if (k == "R") {
      p.R = x;
    } else if (k == "r") {
      p.r = x;
    } else if (k == "LD") {
      p.LD = x;
    } else if (k == "LR") {
      p.LR = x;
    } else {
      throw Error("three_compartment: unknown key '" + k + "' (F, R, r, LD, LR)");
    }
  }
}

bool is_body_region(const std::string& name) {
  for (const auto& row : kBodyRegionNames) {
    if (name == row.name) return true;
  }
  return false;
}

py::dict range_dict(const Range& r) {
  py::dict d;
  d["lower"] = r.lower;
  d["upper"] = r.upper;
  d["lower_closed"] = r.lower_closed;
  d["upper_closed"] = r.upper_closed;
  return d;
}

// halfjoint.options(): {name: {kind, default, range, choices, doc, fatigue}}.
py::dict options_listing() {
  const Draft defaults;
  py::dict out;
  for (const OptionSpec& spec : kOptions) {
    py::dict d;
    d["kind"] = kind_name(spec.kind);
    d["default"] = spec.get(defaults);
    d["range"] = spec.kind == Kind::Number || spec.kind == Kind::Integer
                     ? py::object(range_dict(spec.range))
                     : py::object(py::none());
    d["choices"] = spec.choices();
    d["doc"] = spec.doc;
    d["per_half_joint"] = spec.fatigue;
    out[spec.name] = d;
  }
  return out;
}

}  // namespace

SimulationOptions parse_simulation_options(const py::kwargs& kw) {
  Draft draft;
  for (const auto& item : kw) {
    const std::string key = item.first.cast<std::string>();
    const OptionSpec* spec = find_option(key);
    if (spec == nullptr) {
      throw Error("Simulation: unknown option '" + key + "' (options: " + option_names(false) +
                  ")");
    }
    spec->set(draft, item.second);
  }
  SimulationOptions o = draft.options;
  o.fatigue.curve = parse_endurance_curve(draft.curve, draft.region);
  o.fatigue.three_compartment = three_compartment_params(draft.three_compartment);
  o.validate();
  return o;
}

// region="elbow" alone selects that region's standard tables: the Frey-Law & Avin curve
// and the Frey-Law 2012 three-compartment F, R (whichever `model` uses); curve=, model=,
// three_compartment= (a table name or dict(F=, R=, r=, LD=, LR=)) override.
FatigueParams parse_half_joint_fatigue(FatigueParams p, const py::kwargs& kw) {
  Draft draft;
  draft.options.fatigue = p;
  std::optional<std::string> curve, region;
  std::optional<py::object> three_compartment;
  for (const auto& item : kw) {
    const std::string key = item.first.cast<std::string>();
    const OptionSpec* spec = find_option(key);
    if (spec == nullptr || !spec->fatigue) {
      throw Error("set_half_joint_fatigue: unknown option '" + key +
                  "' (options: " + option_names(true) + ")");
    }
    if (key == "curve") {
      curve = text("curve", item.second);
    } else if (key == "region") {
      region = text("region", item.second);
    } else if (key == "three_compartment") {
      three_compartment = py::reinterpret_borrow<py::object>(item.second);
    } else {
      spec->set(draft, item.second);
    }
  }
  p = draft.options.fatigue;
  if (curve || region) {
    const std::string c = curve ? *curve : (region ? "frey_law" : to_string(p.curve.kind));
    p.curve = parse_endurance_curve(c, region ? *region : to_string(p.curve.region));
  }
  if (three_compartment) {
    if (py::isinstance<py::str>(*three_compartment)) {
      p.three_compartment = three_compartment_params(three_compartment->cast<std::string>());
    } else if (py::isinstance<py::dict>(*three_compartment)) {
      set_three_compartment_dict(p.three_compartment, three_compartment->cast<py::dict>());
    } else {
      throw Error("three_compartment: expected a table name or a dict(F=, R=, r=)");
    }
  } else if (region) {
    p.three_compartment = three_compartment_params(is_body_region(*region) ? *region : "general");
  }
  return p;
}

py::dict half_joint_fatigue_dict(const FatigueParams& p) {
  Draft draft;
  draft.options.fatigue = p;
  draft.curve = to_string(p.curve.kind);
  draft.region = to_string(p.curve.region);
  py::dict d;
  for (const OptionSpec& spec : kOptions) {
    if (spec.fatigue && std::string(spec.name) != "three_compartment") {
      d[spec.name] = spec.get(draft);
    }
  }
  py::dict tc;
  tc["F"] = p.three_compartment.F;
  tc["R"] = p.three_compartment.R;
  tc["r"] = p.three_compartment.r;
  tc["LD"] = p.three_compartment.LD;
  tc["LR"] = p.three_compartment.LR;
  d["three_compartment"] = tc;
  return d;
}

void expose_options(py::module_& m) {
  m.def("options", &options_listing,
        "Every option of Simulation(...): {name: {kind ('number', 'integer', 'flag', "
        "'choice'), default, range (lower, upper, lower_closed, upper_closed, or None), "
        "choices [(name, doc)], doc, per_half_joint (also a key of "
        "set_half_joint_fatigue)}}. Defaults are the core's.");
}

}  // namespace halfjoint::python
