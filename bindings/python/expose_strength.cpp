// Strength table, population scaling, posture-dependent strengths and percent capable
// (MODEL.md section 3; docs/STRENGTH.md). Conversions only: the logic is in the core.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "convert.hpp"
#include "expose.hpp"
#include "halfjoint/strength.hpp"
#include "halfjoint/strength_decrement.hpp"
#include "halfjoint/strength_table.hpp"
#include "skeleton_handle.hpp"
#include "strength_handle.hpp"

namespace halfjoint::python {
namespace {

py::object number_or_none(double v) {
  return std::isnan(v) ? py::object(py::none()) : py::float_(v);
}

py::list table_rows(const StrengthTable& table) {
  py::list rows;
  for (const StrengthRow& r : table.rows()) {
    py::dict d;
    d["action"] = r.action;
    d["sex"] = to_string(r.sex);
    d["model"] = to_string(r.curve);
    d["base"] = r.base.empty() ? py::object(py::none()) : py::str(r.base);
    for (int i = 0; i < 4; ++i) d[py::str("p" + std::to_string(i + 1))] = number_or_none(r.p[i]);
    d["assumed"] = r.assumed;
    d["source"] = r.source;
    for (const auto& [name, value] : r.extra) d[py::str(name)] = value;
    d["line"] = r.line;
    rows.append(d);
  }
  return rows;
}

StrengthTable load_table(const py::object& table, const py::object& table_text) {
  if (!table.is_none() && !table_text.is_none()) {
    throw Error("table and table_text: give one of them, not both");
  }
  if (!table_text.is_none()) {
    if (!py::isinstance<py::str>(table_text)) throw Error("table_text: expected a str of CSV");
    return StrengthTable::parse(table_text.cast<std::string>(), "table_text");
  }
  if (!table.is_none()) {
    // str or os.PathLike
    const py::object path = py::module_::import("os").attr("fspath")(table);
    if (!py::isinstance<py::str>(path)) throw Error("table: expected a path to a CSV file");
    return StrengthTable::from_file(path.cast<std::string>());
  }
  return StrengthTable::builtin();
}

// A bone by index or name (against the strength model's snapshot of the skeleton).
int to_bone(const StrengthModel& sm, const py::handle& bone, const std::string& what) {
  if (py::isinstance<py::str>(bone)) {
    const std::string name = bone.cast<std::string>();
    const int i = sm.find_bone(name);
    if (i < 0) throw Error(what + ": unknown bone '" + name + "'");
    return i;
  }
  if (py::isinstance<py::int_>(bone)) {
    const int i = bone.cast<int>();
    if (i < 0 || i >= sm.bone_count()) {
      throw Error(what + ": bone index " + std::to_string(i) + " out of range (skeleton has " +
                  std::to_string(sm.bone_count()) + " bones)");
    }
    return i;
  }
  throw Error(what + ": a bone is given by index (int) or name (str)");
}

// A dof by index, or (bone, axis index).
int to_dof(const StrengthModel& sm, const py::handle& dof, const std::string& what) {
  if (py::isinstance<py::int_>(dof)) return dof.cast<int>();  // range checked by the core
  if (py::isinstance<py::sequence>(dof) && !py::isinstance<py::str>(dof)) {
    auto t = py::reinterpret_borrow<py::sequence>(dof);
    if (t.size() == 2 && py::isinstance<py::int_>(t[1])) {
      const int bone = to_bone(sm, t[0], what);
      const int d = sm.find_dof(bone, t[1].cast<int>());
      if (d < 0) {
        throw Error(what + ": bone '" + sm.bone_name(bone) + "' has no axis " +
                    std::to_string(t[1].cast<int>()));
      }
      return d;
    }
  }
  throw Error(what + ": a dof is given by index (int) or (bone, axis index)");
}

// A half-joint by index, or (bone, axis index, "+" | "-").
int to_half_joint(const StrengthModel& sm, const py::handle& h) {
  const std::string what = "half_joint";
  if (py::isinstance<py::int_>(h)) return h.cast<int>();  // range checked by the core
  if (py::isinstance<py::sequence>(h) && !py::isinstance<py::str>(h)) {
    auto t = py::reinterpret_borrow<py::sequence>(h);
    if (t.size() == 3 && py::isinstance<py::str>(t[2])) {
      const std::string dir = t[2].cast<std::string>();
      if (dir != "+" && dir != "-") throw Error(what + ": direction must be '+' or '-'");
      py::tuple dof = py::make_tuple(t[0], t[1]);
      return half_joint_of(to_dof(sm, dof, what), dir == "+");
    }
  }
  throw Error(what + ": a half-joint is given by index (int) or (bone, axis index, '+' | '-')");
}

py::array_t<bool> assumed_array(const StrengthModel& sm) {
  py::array_t<bool> a(static_cast<py::ssize_t>(sm.half_joint_count()));
  auto m = a.mutable_unchecked<1>();
  for (int h = 0; h < sm.half_joint_count(); ++h) m(h) = sm.assumed(h);
  return a;
}

py::dict population_dict(const StrengthModel& sm) {
  const Population& p = sm.population();
  py::dict d;
  d["sex"] = to_string(p.sex);
  d["percentile"] = p.percentile;
  d["scale"] = p.scale;
  d["body_mass"] = *p.body_mass;
  d["height"] = *p.height;
  d["percentile_scale"] = sm.percentile_factor();
  return d;
}

py::dict assignment_dict(const StrengthModel& sm, int h) {
  const StrengthAssignment& a = sm.assignment(h);
  auto bone = [&](int b) -> py::object {
    if (b == kGravity) return py::str("gravity");
    if (b == kAutoBone) return py::none();
    return py::str(sm.bone_name(b));
  };
  py::dict d;
  d["action"] = sm.action(h);
  d["bones"] = py::make_tuple(bone(a.proximal), bone(a.distal));
  d["dof"] = a.dof >= 0 ? py::object(py::int_(a.dof)) : py::object(py::none());
  d["sign"] = a.sign;
  d["offset_deg"] = a.offset_deg;
  d["scale"] = a.scale;
  d["constant"] = a.constant ? py::object(py::float_(*a.constant)) : py::object(py::none());
  d["assumed"] = sm.assumed(h);
  d["source"] = sm.source(h);
  return d;
}

std::vector<std::string> per_half_joint(const StrengthModel& sm,
                                        const std::string& (StrengthModel::*get)(int) const) {
  std::vector<std::string> v;
  for (int h = 0; h < sm.half_joint_count(); ++h) v.push_back((sm.*get)(h));
  return v;
}

void set_population(StrengthModel& sm, const std::string& sex, double percentile, double scale,
                    std::optional<double> body_mass, std::optional<double> height) {
  Population p;
  p.sex = parse_sex(sex, "sex");
  p.percentile = percentile;
  p.scale = scale;
  p.body_mass = body_mass;
  p.height = height;
  sm.set_population(p);
}

// (proximal, distal) bones of an assignment: names or indices, proximal may be "gravity".
void read_assignment_bones(const StrengthModel& sm, const py::object& bones,
                           StrengthAssignment& a) {
  if (!py::isinstance<py::sequence>(bones) || py::isinstance<py::str>(bones) ||
      py::len(bones) != 2) {
    throw Error("bones: expected (proximal, distal) or None");
  }
  auto t = py::reinterpret_borrow<py::sequence>(bones);
  if (py::isinstance<py::str>(t[0]) && t[0].cast<std::string>() == "gravity") {
    a.proximal = kGravity;
  } else {
    a.proximal = to_bone(sm, t[0], "bones[0] (proximal)");
  }
  a.distal = to_bone(sm, t[1], "bones[1] (distal)");
}

void assign(StrengthModel& sm, const py::handle& half_joint, const std::string& action,
            const py::object& bones, const py::object& dof, double sign, double offset_deg,
            double scale) {
  StrengthAssignment a;
  a.action = action;
  if (!bones.is_none()) read_assignment_bones(sm, bones, a);
  if (!dof.is_none()) a.dof = to_dof(sm, dof, "dof");
  a.sign = sign;
  a.offset_deg = offset_deg;
  a.scale = scale;
  sm.assign(to_half_joint(sm, half_joint), a);
}

py::dict evaluate(StrengthModel& sm, SkeletonHandle& sk, const py::object& fatigue) {
  Workspace& ws = synced_workspace(sm, sk);
  const int n = sm.half_joint_count();
  Eigen::VectorXd f;
  if (!fatigue.is_none()) f = to_vector(fatigue, n, "fatigue");
  Eigen::VectorXd st0(n), st(n), mean(n);
  sm.evaluate(sk.model, ws, fatigue.is_none() ? nullptr : f.data(), st0.data(), st.data(),
              mean.data());
  py::dict d;
  d["st0"] = st0;
  d["strength"] = st;
  d["mean_strength"] = mean;
  d["assumed"] = assumed_array(sm);
  return d;
}

Eigen::VectorXd percent_capable(StrengthModel& sm, SkeletonHandle& sk, const py::object& torque,
                                const py::object& fatigue) {
  Workspace& ws = synced_workspace(sm, sk);
  const int n = sm.half_joint_count();
  const Eigen::VectorXd tau = to_vector(torque, n, "torque");
  Eigen::VectorXd f;
  if (!fatigue.is_none()) f = to_vector(fatigue, n, "fatigue");
  Eigen::VectorXd out(n);
  halfjoint::percent_capable(sk.model, ws, sm, tau, f, out);
  return out;
}

}  // namespace

void expose_strength(py::module_& m) {
  m.def(
      "strength_table",
      [](const py::object& path, const py::object& text) {
        return table_rows(load_table(path, text));
      },
      py::arg("path") = py::none(), py::kw_only(), py::arg("text") = py::none(),
      "Rows of a strength table as dicts: action, sex, model, base, p1..p4 (None when empty), "
      "assumed (bool), source, any extra columns (e.g. evidence) and line. Default: the "
      "built-in table (native/data/strength_table.csv); path= a CSV file, text= CSV text. "
      "See docs/STRENGTH.md.");
  m.def("percentile_scale", py::vectorize(&percentile_scale), py::arg("percentile"),
        "MODEL.md 3: max(0.2, 1 + z 0.277), z the normal quantile of percentile/100, "
        "elementwise. percentile in (0, 100): 5 -> 0.544, 50 -> 1, 95 -> 1.456.");
  m.def("strength_decrement", py::vectorize(&strength_decrement), py::arg("f"),
        "MODEL.md 3 (Clarke 1966): 1 - 0.3 clamp((f - 0.4) / 0.6, 0, 1), elementwise.");
  m.def("normal_quantile", py::vectorize(&normal_quantile), py::arg("p"),
        "Inverse standard normal CDF, p in (0, 1), elementwise (Acklam + one Halley step).");
  m.def("normal_cdf", py::vectorize(&normal_cdf), py::arg("x"), "Standard normal CDF.");

  py::class_<StrengthModel, StrengthHolder>(
      m, "StrengthModel",
      "Posture-dependent strength st0 of every half-joint (MODEL.md 3, docs/STRENGTH.md). "
      "Each half-joint is assigned a table action and the bones whose current world "
      "directions give its angles, so any rig convention works; unassigned half-joints use "
      "the assumed 'generic' row.")
      .def(py::init([](SkeletonHandle& skeleton, const py::object& table,
                       const py::object& table_text) {
             return std::make_shared<StrengthModel>(skeleton.model, load_table(table, table_text));
           }),
           py::arg("skeleton"), py::arg("table") = py::none(), py::kw_only(),
           py::arg("table_text") = py::none(),
           "skeleton: a halfjoint.Skeleton. table: None (built-in table) or a path to a CSV "
           "file; table_text: CSV text instead. Starts as a 50th-percentile male, every "
           "half-joint 'generic'.")
      .def("set_population", &set_population, py::arg("sex") = "male", py::arg("percentile") = 50.0,
           py::arg("scale") = 1.0, py::arg("body_mass") = py::none(),
           py::arg("height") = py::none(),
           "sex: 'male' or 'female'. percentile in (0, 100): strengths x max(0.2, 1 + z 0.277). "
           "scale: a further multiplier (> 0). body_mass (kg) and height (m) feed the Anderson "
           "lower-limb rows; None: the reference subject (75 kg / 1.75 m male, 62 kg / 1.65 m "
           "female).")
      .def_property_readonly("population", &population_dict,
                             "dict: sex, percentile, scale, body_mass, height, percentile_scale.")
      .def(
          "set_gravity",
          [](StrengthModel& sm, const py::handle& g) { sm.set_gravity(to_vec3(g, "gravity")); },
          py::arg("gravity"),
          "Direction of gravity for angle-to-vertical features (Chaffin's shoulder angle). "
          "Default (0, 0, -1); only the direction counts.")
      .def("assign", &assign, py::arg("half_joint"), py::arg("action"), py::kw_only(),
           py::arg("bones") = py::none(), py::arg("dof") = py::none(), py::arg("sign") = 1.0,
           py::arg("offset_deg") = 0.0, py::arg("scale") = 1.0,
           "Assigns a table action to a half-joint.\n"
           "half_joint: index (2*dof for d+, 2*dof+1 for d-) or (bone, axis index, '+'|'-').\n"
           "bones: (proximal, distal), names or indices; the angle goes from the proximal "
           "bone's direction (head->tail) to the distal's. proximal may be 'gravity' (the "
           "downward vertical). None: (parent, the half-joint's bone) for angle actions, "
           "e.g. (upper arm, forearm) for an elbow dof on the forearm; (the bone, its only "
           "child) for chaffin_shoulder, e.g. (upper arm, forearm) for a shoulder dof.\n"
           "dof: None = unsigned angle between the directions, 0..180 deg (0 = straight "
           "joint). A dof (index or (bone, axis)) = the signed angle about its current world "
           "axis, for actions whose zero is not a straight joint (hip, ankle).\n"
           "sign (+1/-1) and offset_deg: angle = wrap(sign * measured + offset_deg) in the "
           "table's convention (e.g. hip: dof=hip axis, offset_deg=180 for a pelvis bone "
           "pointing up; ankle: offset_deg=-90). chaffin_shoulder takes none of dof, sign, "
           "offset.\n"
           "scale: multiplier (> 0) for this half-joint.")
      .def(
          "set_constant",
          [](StrengthModel& sm, const py::handle& half_joint, double newton_metres) {
            sm.set_constant(to_half_joint(sm, half_joint), newton_metres);
          },
          py::arg("half_joint"), py::arg("newton_metres"),
          "A constant strength (N m, > 0, 50th percentile of the chosen sex; population "
          "scaling still applies) instead of the table: no posture dependence.")
      .def(
          "reset",
          [](StrengthModel& sm, const py::handle& half_joint) {
            sm.reset(to_half_joint(sm, half_joint));
          },
          py::arg("half_joint"), "Back to the assumed 'generic' row.")
      .def(
          "assignment",
          [](const StrengthModel& sm, const py::handle& h) {
            return assignment_dict(sm, to_half_joint(sm, h));
          },
          py::arg("half_joint"),
          "dict: action, bones (names; 'gravity'; None when not used), dof, sign, offset_deg, "
          "scale, constant, assumed, source.")
      .def(
          "describe", [](const StrengthModel& sm, int h) { return sm.describe(h); },
          py::arg("half_joint"))
      .def("evaluate", &evaluate, py::arg("skeleton"), py::arg("fatigue") = py::none(),
           "Strengths at the skeleton's current angles: dict of (n_half_joints,) arrays st0 "
           "(population-scaled, before fatigue), strength (st0 x strength_decrement(fatigue)), "
           "mean_strength (the 50th percentile at this fatigue, used by percent_capable), "
           "assumed (bool). fatigue: None (0) or (n_half_joints,).")
      .def("percent_capable", &percent_capable, py::arg("skeleton"), py::arg("torque"),
           py::arg("fatigue") = py::none(),
           "MODEL.md 3: 100 Phi((st_mean - torque) / (0.277 st_mean)) per half-joint, st_mean "
           "the 50th-percentile strength of the chosen sex at this posture and fatigue. "
           "torque: (n_half_joints,) half-joint torques, N m.")
      .def_property_readonly("n_half_joints", &StrengthModel::half_joint_count)
      .def_property_readonly(
          "actions",
          [](const StrengthModel& sm) { return per_half_joint(sm, &StrengthModel::action); },
          "Action per half-joint ('generic', 'constant' or a table action).")
      .def_property_readonly("assumed", &assumed_array,
                             "Per half-joint: True when its value has no source (assumed row or "
                             "generic).")
      .def_property_readonly(
          "sources",
          [](const StrengthModel& sm) { return per_half_joint(sm, &StrengthModel::source); },
          "Source text per half-joint ('user constant' for set_constant).")
      .def_property_readonly(
          "table", [](const StrengthModel& sm) { return table_rows(sm.table()); },
          "The rows of this model's table, as strength_table() gives them.")
      .def_property_readonly("table_actions",
                             [](const StrengthModel& sm) { return sm.table().actions(); });
}

}  // namespace halfjoint::python
