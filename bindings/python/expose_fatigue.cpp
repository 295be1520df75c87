// Python surface of the fatigue model: eq. (1) and its alternatives (max_holding_time),
// one half-joint over a series of steps (simulate_half_joint, MODEL.md section 8) and the
// per-frame bank (FatigueBank). numpy in and out; every loop runs in C++.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "expose.hpp"
#include "halfjoint/endurance.hpp"
#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/limits.hpp"
#include "halfjoint/sizes.hpp"
#include "halfjoint/three_compartment.hpp"

namespace halfjoint::python {

namespace py = pybind11;

namespace {

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using BoolArray = py::array_t<bool, py::array::c_style>;

bool is_python_scalar(const py::handle& value) {
  return py::isinstance<py::float_>(value) || py::isinstance<py::int_>(value);
}

// Any array-like of numbers as a C-contiguous float64 array; Error naming `what` if not.
DoubleArray to_double_array(const py::handle& value, const std::string& what) {
  DoubleArray a;
  try {
    a = DoubleArray::ensure(value);
  } catch (const py::error_already_set&) {
    a = DoubleArray();
  }
  if (!a) throw Error(what + ": expected a number or an array of numbers");
  return a;
}

// A float or a 1-D array of n values: the per-step input of simulate_half_joint / step.
// Returns the stride (0: one value for every step) and keeps the array alive in `hold`.
std::size_t scalar_or_series(const py::handle& value, std::size_t n, const std::string& what,
                             const std::string& length_name, DoubleArray& hold) {
  hold = to_double_array(value, what);
  if (hold.ndim() == 0) return 0;
  if (hold.ndim() != 1) {
    throw Error(what + " must be a float or a 1-D array, got a " + std::to_string(hold.ndim()) +
                "-D array");
  }
  if (static_cast<std::size_t>(hold.shape(0)) != n) {
    throw Error(what + " has length " + std::to_string(hold.shape(0)) + " but " + length_name +
                " has length " + std::to_string(n));
  }
  return 1;
}

DoubleArray one_d(const py::handle& value, const std::string& what) {
  DoubleArray a = to_double_array(value, what);
  if (a.ndim() != 1) {
    throw Error(what + " must be a 1-D array, got a " + std::to_string(a.ndim()) + "-D array");
  }
  return a;
}

// The output arrays of one call and the FatigueOutputs pointing into them. The nine float
// outputs are rows of one (9, n) block, each returned as a view of it: one large allocation
// is backed by transparent huge pages where the kernel offers them, nine separate ones of
// n doubles mostly are not, and their first-touch page faults cost more than the loop
// (1M steps: 55 ms against 12 ms on the benchmark machine, docs/BENCHMARKS.md). A view
// keeps the whole block alive.
struct OutputArrays {
  explicit OutputArrays(std::size_t count) : OutputArrays(signed_size(count)) {}
  explicit OutputArrays(py::ssize_t n)
      : block({kFloatOutputs, n}),
        fatigue(row(0, n)),
        normalized_torque(row(1, n)),
        strength(row(2, n)),
        mht(row(3, n)),
        fatigue_factor(row(4, n)),
        recovery_factor(row(5, n)),
        mean_normalized_torque(row(6, n)),
        mdr(row(7, n)),
        window(row(8, n)),
        overloaded(n),
        exhausted(n) {}

  static constexpr py::ssize_t kFloatOutputs = 9;
  py::array_t<double> row(py::ssize_t k, py::ssize_t n) {
    return py::array_t<double>({n}, {static_cast<py::ssize_t>(sizeof(double))},
                               block.mutable_data() + k * n, block);
  }

  FatigueOutputs pointers() {
    FatigueOutputs out;
    out.fatigue = fatigue.mutable_data();
    out.normalized_torque = normalized_torque.mutable_data();
    out.strength = strength.mutable_data();
    out.mht = mht.mutable_data();
    out.fatigue_factor = fatigue_factor.mutable_data();
    out.recovery_factor = recovery_factor.mutable_data();
    out.mean_normalized_torque = mean_normalized_torque.mutable_data();
    out.mdr = mdr.mutable_data();
    out.window = window.mutable_data();
    out.overloaded = overloaded.mutable_data();
    out.exhausted = exhausted.mutable_data();
    return out;
  }

  py::dict to_dict() const {
    py::dict d;
    d["fatigue"] = fatigue;
    d["normalized_torque"] = normalized_torque;
    d["strength"] = strength;
    d["mht"] = mht;
    d["fatigue_factor"] = fatigue_factor;
    d["recovery_factor"] = recovery_factor;
    d["mean_normalized_torque"] = mean_normalized_torque;
    d["mdr"] = mdr;
    d["window"] = window;
    d["overloaded"] = overloaded;
    d["exhausted"] = exhausted;
    return d;
  }

  py::array_t<double> block;  // (9, n): the rows below
  py::array_t<double> fatigue, normalized_torque, strength, mht, fatigue_factor, recovery_factor,
      mean_normalized_torque, mdr, window;
  BoolArray overloaded, exhausted;
};

FatigueParams make_params(const std::string& factors, const std::string& integrator, double w_rest,
                          double w_load, const std::string& curve, const std::string& region,
                          const std::string& model, const std::string& three_compartment,
                          double bin_width) {
  FatigueParams p;
  p.factors = parse_factor_mode(factors);
  p.integrator = parse_integrator(integrator);
  p.w_rest = w_rest;
  p.w_load = w_load;
  p.curve = parse_endurance_curve(curve, region);
  p.model = parse_fatigue_model(model);
  p.three_compartment = three_compartment_params(three_compartment);
  p.bin_width = bin_width;
  p.validate();
  return p;
}

// A FatigueBank argument: one value for every half-joint, or a sequence of n values.
template <typename T>
std::vector<T> per_half_joint(const py::object& value, std::size_t n, const std::string& what) {
  if (py::isinstance<py::str>(value) || is_python_scalar(value)) {
    return std::vector<T>(n, value.cast<T>());
  }
  if (!py::isinstance<py::sequence>(value) && !py::isinstance<py::array>(value)) {
    throw Error(what + ": expected one value or a sequence of " + std::to_string(n));
  }
  const py::sequence seq = py::reinterpret_borrow<py::sequence>(value);
  if (static_cast<std::size_t>(py::len(seq)) != n) {
    throw Error(what + " has length " + std::to_string(py::len(seq)) + " but the bank has " +
                std::to_string(n) + " half-joints");
  }
  std::vector<T> out;
  out.reserve(n);
  for (const py::handle& item : seq) out.push_back(item.cast<T>());
  return out;
}

py::object max_holding_time_py(const py::object& T, const std::string& curve,
                               const std::string& region) {
  const EnduranceCurve c = parse_endurance_curve(curve, region);
  const DoubleArray a = to_double_array(T, "T");
  const double* in = a.data();
  const auto n = static_cast<std::size_t>(a.size());
  for (std::size_t i = 0; i < n; ++i) {
    const std::string name = a.ndim() == 0 ? "T" : "T[" + std::to_string(i) + "]";
    if (!std::isfinite(in[i])) throw Error(name + " must be finite, got " + std::to_string(in[i]));
    if (in[i] < 0.0) throw Error(name + " must be >= 0, got " + std::to_string(in[i]));
  }
  if (a.ndim() == 0) return py::float_(max_holding_time(c, in[0]));
  py::array_t<double> out(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()));
  double* o = out.mutable_data();
  for (std::size_t i = 0; i < n; ++i) o[i] = max_holding_time(c, in[i]);
  return out;
}

py::dict simulate_half_joint_py(const py::object& torque, const py::object& strength,
                                const py::object& dt, const std::string& factors,
                                const std::string& integrator, double w_rest, double w_load,
                                double initial_fatigue, const std::string& curve,
                                const std::string& region, const std::string& model,
                                const std::string& three_compartment, double bin_width) {
  const FatigueParams params = make_params(factors, integrator, w_rest, w_load, curve, region,
                                           model, three_compartment, bin_width);
  const DoubleArray tau = one_d(torque, "torque");
  const auto n = static_cast<std::size_t>(tau.shape(0));
  DoubleArray st_hold, dt_hold;
  const std::size_t st_stride = scalar_or_series(strength, n, "strength", "torque", st_hold);
  const std::size_t dt_stride = scalar_or_series(dt, n, "dt", "torque", dt_hold);
  OutputArrays out(n);
  FatigueOutputs ptr = out.pointers();
  {
    py::gil_scoped_release release;
    simulate_half_joint(n, tau.data(), st_hold.data(), st_stride, dt_hold.data(), dt_stride, params,
                        initial_fatigue, ptr);
  }
  return out.to_dict();
}

FatigueBank make_bank(std::size_t n, const py::object& factors, const py::object& integrator,
                      const py::object& w_rest, const py::object& w_load, const py::object& curve,
                      const py::object& region, const py::object& model,
                      const py::object& three_compartment, double bin_width) {
  // Before the per-half-joint vectors are allocated: FatigueBank(10**9) is an Error naming
  // n, not a MemoryError.
  require_size(n, kMaxBankHalfJoints, "FatigueBank: n (half-joints)");
  const auto f = per_half_joint<std::string>(factors, n, "factors");
  const auto in = per_half_joint<std::string>(integrator, n, "integrator");
  const auto wr = per_half_joint<double>(w_rest, n, "w_rest");
  const auto wl = per_half_joint<double>(w_load, n, "w_load");
  const auto c = per_half_joint<std::string>(curve, n, "curve");
  const auto r = per_half_joint<std::string>(region, n, "region");
  const auto m = per_half_joint<std::string>(model, n, "model");
  const auto t = per_half_joint<std::string>(three_compartment, n, "three_compartment");
  std::vector<FatigueParams> params;
  params.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    params.push_back(make_params(f[i], in[i], wr[i], wl[i], c[i], r[i], m[i], t[i], bin_width));
  }
  return FatigueBank(std::move(params));
}

py::dict bank_step(FatigueBank& bank, const py::object& torque, const py::object& st0, double dt) {
  const std::size_t n = bank.size();
  const DoubleArray tau = one_d(torque, "torque");
  if (static_cast<std::size_t>(tau.shape(0)) != n) {
    throw Error("torque has length " + std::to_string(tau.shape(0)) + " but the bank has " +
                std::to_string(n) + " half-joints");
  }
  DoubleArray st_hold;
  const std::size_t stride = scalar_or_series(st0, n, "st0", "torque", st_hold);
  std::vector<double> st_values;
  const double* st = st_hold.data();
  if (stride == 0) {
    st_values.assign(n, st_hold.data()[0]);
    st = st_values.data();
  }
  OutputArrays out(n);
  FatigueOutputs ptr = out.pointers();
  bank.step(tau.data(), st, dt, ptr);
  return out.to_dict();
}

void bank_set_fatigue(FatigueBank& bank, const py::object& fatigue) {
  DoubleArray hold;
  const std::size_t stride = scalar_or_series(fatigue, bank.size(), "fatigue", "the bank", hold);
  std::vector<double> values(bank.size());
  for (std::size_t i = 0; i < bank.size(); ++i) values[i] = hold.data()[i * stride];
  bank.set_fatigue(values);
}

constexpr const char* kSimulateDoc = R"doc(
One half-joint over a series of steps, MODEL.md sections 3-4 (the loop runs in C++).

torque      (n,) muscle torque tau >= 0, N m
strength    (n,) or float: st0, the strength before the fatigue decrement, N m
dt          float seconds, or (n,) per step
factors     "continuous" (default) or "paper_literal"
integrator  "exact" (default) or "paper_euler"
w_rest, w_load  floating-average windows at rest / under load, s
initial_fatigue fatigue level before the first step, in [0, 1]
curve       endurance curve: "manenica" (eq. 1), "rohmert", "rohmert_ce", "frey_law"
region      Frey-Law region: "general", "ankle", "trunk", "elbow", "hand", "knee", "shoulder"
model       "paper" or "three_compartment" (Xia & Frey-Law 2008 with Looft's r)
three_compartment  parameter set name ("general", "elbow", ..., "rakshit_elbow_flexor_male")
bin_width   history resolution of the floating average, s, <= 0.05

Returns a dict of (n,) arrays, one value per step: "fatigue" (after the step),
"normalized_torque", "strength" (st after the decrement), "mht", "fatigue_factor",
"recovery_factor", "mean_normalized_torque", "mdr", "window" (the values the step used),
"overloaded" and "exhausted" (bool). The nine float arrays are rows of one (9, n) block
(views: one allocation, whose first touch is cheaper); keeping one keeps the block alive.
Bad input raises ValueError naming the argument.
)doc";

}  // namespace

void expose_fatigue(py::module_& m) {
  m.def("max_holding_time", &max_holding_time_py, py::arg("T"), py::arg("curve") = "manenica",
        py::arg("region") = "general",
        "Maximum holding time in seconds at normalized torque T (a fraction of strength), "
        "elementwise: eq. (1) of the paper (Manenica 1986) or an alternative curve "
        "('rohmert', 'rohmert_ce', 'frey_law' with a region).");

  m.def("simulate_half_joint", &simulate_half_joint_py, py::arg("torque"), py::arg("strength"),
        py::arg("dt"), py::arg("factors") = "continuous", py::arg("integrator") = "exact",
        py::arg("w_rest") = kDefaultWindowRest, py::arg("w_load") = kDefaultWindowLoad,
        py::kw_only(), py::arg("initial_fatigue") = 0.0, py::arg("curve") = "manenica",
        py::arg("region") = "general", py::arg("model") = "paper",
        py::arg("three_compartment") = "general", py::arg("bin_width") = kMaxBinWidth,
        kSimulateDoc);

  m.def(
      "three_compartment_endurance_time",
      [](double TL, const std::string& name) {
        return three_compartment_endurance_time(TL, three_compartment_params(name));
      },
      py::arg("TL"), py::arg("three_compartment") = "general",
      "Closed-form endurance time (s) of a sustained hold at target load TL under the "
      "three-compartment model: -ln(1 - R(1-TL)/(F TL)) / R; inf if it never fails.");

  py::class_<FatigueBank::State>(m, "FatigueBankState",
                                 "A saved FatigueBank state (copyable; restore() it later).")
      .def("__copy__", [](const FatigueBank::State& s) { return s; })
      .def(
          "__deepcopy__", [](const FatigueBank::State& s, const py::dict&) { return s; },
          py::arg("memo"))
      .def_property_readonly("fatigue", [](const FatigueBank::State& s) {
        return py::array_t<double>(signed_size(s.fatigue.size()), s.fatigue.data());
      });

  py::class_<FatigueBank>(m, "FatigueBank",
                          "n half-joints stepped together (the per-frame loop). Each parameter "
                          "is one value for all or a sequence of n values.")
      .def(py::init(&make_bank), py::arg("n"), py::arg("factors") = "continuous",
           py::arg("integrator") = "exact", py::arg("w_rest") = kDefaultWindowRest,
           py::arg("w_load") = kDefaultWindowLoad, py::arg("curve") = "manenica",
           py::arg("region") = "general", py::arg("model") = "paper",
           py::arg("three_compartment") = "general", py::arg("bin_width") = kMaxBinWidth)
      .def("__len__", &FatigueBank::size)
      .def("step", &bank_step, py::arg("torque"), py::arg("st0"), py::arg("dt"),
           "One step of dt seconds: torque (n,) >= 0, st0 (n,) or float > 0. Returns the "
           "same dict of (n,) arrays as simulate_half_joint.")
      .def_property_readonly("fatigue",
                             [](const FatigueBank& b) {
                               return py::array_t<double>(signed_size(b.size()),
                                                          b.fatigue().data());
                             })
      .def("set_fatigue", &bank_set_fatigue, py::arg("fatigue"),
           "Sets the fatigue level of every half-joint (float or (n,) in [0, 1]).")
      .def("history_length", &FatigueBank::history_length, py::arg("i"))
      .def("reset", &FatigueBank::reset)
      .def("save", &FatigueBank::save)
      .def("restore", &FatigueBank::restore, py::arg("state"));
}

}  // namespace halfjoint::python
