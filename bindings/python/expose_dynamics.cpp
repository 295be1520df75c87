// Python surface of the inverse dynamics and the smoothing differentiator
// (inverse_dynamics.hpp, savitzky_golay.hpp; docs/DYNAMICS.md). Only conversions here.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "convert.hpp"
#include "expose.hpp"
#include "halfjoint/inverse_dynamics.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/limits.hpp"
#include "halfjoint/savitzky_golay.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/sizes.hpp"
#include "skeleton_handle.hpp"

namespace halfjoint::python {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A float64 array as frames x columns: 1-D (columns = n, one frame) or 2-D. `batch` says
// which; every value finite.
RowMatrix to_frames(const py::handle& value, Eigen::Index columns, const std::string& what,
                    bool* batch) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
  if (!a || (a.ndim() != 1 && a.ndim() != 2)) {
    throw Error(what + ": expected a 1-D or 2-D array of numbers");
  }
  const Eigen::Index rows = a.ndim() == 1 ? 1 : a.shape(0);
  const Eigen::Index cols = a.ndim() == 1 ? a.shape(0) : a.shape(1);
  if (columns >= 0 && cols != columns) {
    throw Error(what + ": expected " + std::to_string(columns) + " values per frame, got " +
                std::to_string(cols));
  }
  *batch = a.ndim() == 2;
  RowMatrix m = Eigen::Map<const RowMatrix>(a.data(), rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    for (Eigen::Index c = 0; c < cols; ++c) {
      if (!std::isfinite(m(r, c))) {
        throw Error(what + ": frame " + std::to_string(r) + " value " + std::to_string(c) +
                    " is not finite");
      }
    }
  }
  return m;
}

// Per-frame 3-vectors: (3,) for every frame or (frames, 3).
RowMatrix to_vec3_frames(const py::handle& value, Eigen::Index frames, const std::string& what) {
  bool batch = false;
  RowMatrix m = to_frames(value, 3, what, &batch);
  if (!batch) return m.replicate(frames, 1);
  if (m.rows() != frames) {
    throw Error(what + ": expected " + std::to_string(frames) + " frames, got " +
                std::to_string(m.rows()));
  }
  return m;
}

std::vector<PointLoad> parse_loads(const Skeleton& model, const py::iterable& loads) {
  std::vector<PointLoad> out;
  size_t k = 0;
  for (const py::handle& item : loads) {
    const std::string who = "loads[" + std::to_string(k++) + "]";
    auto t = py::reinterpret_borrow<py::sequence>(item);
    if (t.size() != 3) throw Error(who + ": expected (bone, point, force)");
    out.push_back({to_bone_index(model, t[0], who), to_vec3(t[1], who + " point"),
                   to_vec3(t[2], who + " force")});
  }
  return out;
}

std::vector<Support> parse_supports(const Skeleton& model, const py::iterable& supports,
                                    const std::string& what) {
  std::vector<Support> out;
  size_t k = 0;
  for (const py::handle& item : supports) {
    const std::string who = what + "[" + std::to_string(k++) + "]";
    auto t = py::reinterpret_borrow<py::sequence>(item);
    if (t.size() != 2) throw Error(who + ": expected (bone, point)");
    out.push_back({to_bone_index(model, t[0], who), to_vec3(t[1], who + " point")});
  }
  return out;
}

py::dict inverse_dynamics_py(SkeletonHandle& sk, const py::handle& q_in, const py::handle& qd_in,
                             const py::handle& qdd_in, const py::iterable& loads,
                             const py::handle& gravity, const py::iterable& supports,
                             const py::object& supports_per_frame, const std::string& split,
                             bool rest_points, const py::handle& root_velocity,
                             const py::handle& root_acceleration,
                             const py::handle& root_angular_velocity,
                             const py::handle& root_angular_acceleration) {
  const Skeleton& model = sk.model;
  const int n = model.dof_count();
  bool batch = false, batch_qd = false, batch_qdd = false;
  const RowMatrix q = to_frames(q_in, n, "q", &batch);
  const RowMatrix qd = to_frames(qd_in, n, "qd", &batch_qd);
  const RowMatrix qdd = to_frames(qdd_in, n, "qdd", &batch_qdd);
  const Eigen::Index frames = q.rows();
  if (qd.rows() != frames || qdd.rows() != frames || batch_qd != batch || batch_qdd != batch) {
    throw Error("q, qd and qdd must have the same shape");
  }
  const RowMatrix v0 = to_vec3_frames(root_velocity, frames, "root_velocity");
  const RowMatrix a0 = to_vec3_frames(root_acceleration, frames, "root_acceleration");
  const RowMatrix w0 = to_vec3_frames(root_angular_velocity, frames, "root_angular_velocity");
  const RowMatrix al0 =
      to_vec3_frames(root_angular_acceleration, frames, "root_angular_acceleration");

  LoadCase base;
  base.split = parse_support_split(split);
  base.gravity = to_vec3(gravity, "gravity");
  base.loads = parse_loads(model, loads);
  base.supports = parse_supports(model, supports, "supports");
  std::vector<std::vector<Support>> per_frame;
  if (!supports_per_frame.is_none()) {
    size_t f = 0;
    for (const py::handle& item : supports_per_frame.cast<py::iterable>()) {
      per_frame.push_back(parse_supports(model, item.cast<py::iterable>(),
                                         "supports_per_frame[" + std::to_string(f++) + "]"));
    }
    if (signed_size(per_frame.size()) != frames) {
      throw Error("supports_per_frame: expected " + std::to_string(frames) + " lists, got " +
                  std::to_string(per_frame.size()));
    }
  }
  validate(model, base);
  for (const auto& s : per_frame) {
    LoadCase check = base;
    check.supports = s;
    validate(model, check);
  }

  RowMatrix tau(frames, n), ground_force(frames, 3), ground_moment(frames, 3), shares(frames, 2);
  Eigen::VectorXd support_t(frames), t_unclamped(frames);
  Eigen::Array<bool, Eigen::Dynamic, 1> tipping(frames);
  DynamicsWorkspace dws(model);
  Workspace pose(model);
  LoadCase lc = base;
  Eigen::VectorXd qf(n), qdf(n), qddf(n), tauf(n);
  for (Eigen::Index f = 0; f < frames; ++f) {
    qf = q.row(f).transpose();
    qdf = qd.row(f).transpose();
    qddf = qdd.row(f).transpose();
    const std::vector<Support>& rest_supports = per_frame.empty() ? base.supports : per_frame[f];
    lc.supports = rest_supports;
    if (rest_points) {  // carried to this frame's pose, as Simulation does
      forward_kinematics(model, qf, pose);
      for (size_t k = 0; k < lc.loads.size(); ++k) {
        lc.loads[k].point = transform_point(pose, base.loads[k].bone, base.loads[k].point);
      }
      for (Support& s : lc.supports) s.point = transform_point(pose, s.bone, s.point);
    }
    RootMotion root;
    root.linear_velocity = v0.row(f).transpose();
    root.linear_acceleration = a0.row(f).transpose();
    root.angular_velocity = w0.row(f).transpose();
    root.angular_acceleration = al0.row(f).transpose();
    inverse_dynamics(model, qf, qdf, qddf, root, lc, dws, tauf);
    tau.row(f) = tauf.transpose();
    ground_force.row(f) = dws.ground_force.transpose();
    ground_moment.row(f) = dws.ground_moment.transpose();
    shares.row(f) << (dws.split.count > 0 ? dws.split.share[0] : 0.0),
        (dws.split.count > 1 ? dws.split.share[1] : 0.0);
    support_t[f] = dws.split.t;
    t_unclamped[f] = dws.split.t_unclamped;
    tipping[f] = dws.split.tipping;
  }
  py::dict d;
  auto frame_or_batch = [&](const RowMatrix& m) -> py::object {
    if (batch) return py::cast(m);
    return py::cast(Eigen::VectorXd(m.row(0).transpose()));
  };
  d["muscle_torque"] = frame_or_batch(tau);
  d["ground_force"] = frame_or_batch(ground_force);
  d["ground_moment"] = frame_or_batch(ground_moment);
  d["support_shares"] = frame_or_batch(shares);
  if (batch) {
    d["support_t"] = support_t;
    d["support_t_unclamped"] = t_unclamped;
    py::array_t<bool> tip(frames);
    std::copy(tipping.data(), tipping.data() + frames, tip.mutable_data());
    d["tipping"] = tip;
  } else {
    d["support_t"] = support_t[0];
    d["support_t_unclamped"] = t_unclamped[0];
    d["tipping"] = static_cast<bool>(tipping[0]);
  }
  return d;
}

py::dict smooth_derivatives_py(const py::handle& samples, double dt, int window, int order) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(samples);
  if (!a || (a.ndim() != 1 && a.ndim() != 2)) {
    throw Error("samples: expected a 1-D (frames) or 2-D (frames, channels) array of numbers");
  }
  // A 1-D array is one channel over frames. savitzky_golay names a non-finite sample.
  const bool batch = a.ndim() == 2;
  const Eigen::Index frames = a.shape(0), channels = batch ? a.shape(1) : 1;
  const Eigen::MatrixXd series = Eigen::Map<const RowMatrix>(a.data(), frames, channels);
  const SmoothedSeries s = savitzky_golay(series, dt, window, order);
  py::dict d;
  auto shaped = [&](const Eigen::MatrixXd& x) -> py::object {
    if (batch) return py::cast(RowMatrix(x));
    return py::cast(Eigen::VectorXd(x.col(0)));
  };
  d["value"] = shaped(s.value);
  d["velocity"] = shaped(s.velocity);
  d["acceleration"] = shaped(s.acceleration);
  return d;
}

// The statics of Simulation::step over frames (MODEL.md 2): per frame forward kinematics and
// centre of mass at q, the supports carried from rest to the pose (as Simulation does), the
// muscle torques and the two-foot split. Same functions, same bits as Simulation::step.
py::dict static_muscle_torques_py(SkeletonHandle& sk, const py::handle& q_in,
                                  const py::iterable& supports_per_frame, const py::handle& gravity,
                                  const std::string& split) {
  const Skeleton& model = sk.model;
  const int n = model.dof_count();
  bool batch = false;
  const RowMatrix q = to_frames(q_in, n, "q", &batch);
  if (!batch) throw Error("q: expected a (frames, n_dofs) array");
  const Eigen::Index frames = q.rows();
  LoadCase base;
  base.split = parse_support_split(split);
  base.gravity = to_vec3(gravity, "gravity");
  std::vector<std::vector<Support>> rest;
  size_t f = 0;
  for (const py::handle& item : supports_per_frame) {
    rest.push_back(parse_supports(model, item.cast<py::iterable>(),
                                  "supports_per_frame[" + std::to_string(f++) + "]"));
    LoadCase check = base;
    check.supports = rest.back();
    validate(model, check);
  }
  if (signed_size(rest.size()) != frames) {
    throw Error("supports_per_frame: expected " + std::to_string(frames) + " lists, got " +
                std::to_string(rest.size()));
  }
  RowMatrix tau(frames, n);
  Eigen::VectorXd support_t(frames), t_unclamped(frames);
  py::array_t<bool> tipping(frames);
  Workspace ws(model);
  LoadCase lc = base;
  Eigen::VectorXd qf(n), tauf(n);
  for (Eigen::Index k = 0; k < frames; ++k) {
    qf = q.row(k).transpose();
    forward_kinematics(model, qf, ws);
    center_of_mass(model, ws);
    lc.supports = rest[k];
    for (Support& s : lc.supports) s.point = transform_point(ws, s.bone, s.point);
    muscle_torques(model, ws, lc, tauf);
    tau.row(k) = tauf.transpose();
    const SupportShares sh = split_supports(model, ws, lc);
    support_t[k] = sh.t;
    t_unclamped[k] = sh.t_unclamped;
    tipping.mutable_data()[k] = sh.tipping;
  }
  py::dict d;
  d["muscle_torque"] = tau;
  d["support_t"] = support_t;
  d["support_t_unclamped"] = t_unclamped;
  d["tipping"] = tipping;
  return d;
}

// Simulation's fatigue path over frames, fed with given muscle torques; the simulation itself
// is not changed (its strength model and per-half-joint fatigue models are copied, its
// fatigue levels are the start).
py::dict fatigue_from_torques_py(const Simulation& sim, const py::handle& q_in,
                                 const py::handle& tau_in, double dt) {
  const Skeleton& model = sim.skeleton();
  const int n = model.dof_count(), nh = model.half_joint_count();
  bool batch_q = false, batch_tau = false;
  const RowMatrix q = to_frames(q_in, n, "q", &batch_q);
  const RowMatrix tau = to_frames(tau_in, n, "muscle_torque", &batch_tau);
  if (!batch_q || !batch_tau || q.rows() != tau.rows()) {
    throw Error("q and muscle_torque must both be (frames, n_dofs) arrays of the same shape");
  }
  if (!(dt > 0.0 && dt <= kMaxStepSeconds)) {
    throw Error("dt must be in (0, " + std::to_string(kMaxStepSeconds) + "] s, got " +
                std::to_string(dt));
  }
  std::vector<FatigueParams> params;
  params.reserve(nh);
  for (int h = 0; h < nh; ++h) params.push_back(sim.half_joint_fatigue(h));
  FatigueBank bank(std::move(params));
  bank.set_fatigue(sim.fatigue());
  const Eigen::Index frames = q.rows();
  RowMatrix torque(frames, nh), st0(frames, nh), strength(frames, nh), normalized(frames, nh),
      mht(frames, nh), ff(frames, nh), rf(frames, nh), mean(frames, nh), window(frames, nh),
      mdr(frames, nh), fatigue(frames, nh);
  Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> overloaded(frames, nh),
      exhausted(frames, nh);
  Workspace ws(model);
  Eigen::VectorXd qf(n), tauf(n), tau_h(nh);
  for (Eigen::Index f = 0; f < frames; ++f) {
    qf = q.row(f).transpose();
    tauf = tau.row(f).transpose();
    FatigueOutputs out;
    out.strength = strength.row(f).data();
    out.normalized_torque = normalized.row(f).data();
    out.mht = mht.row(f).data();
    out.fatigue_factor = ff.row(f).data();
    out.recovery_factor = rf.row(f).data();
    out.mean_normalized_torque = mean.row(f).data();
    out.window = window.row(f).data();
    out.mdr = mdr.row(f).data();
    out.fatigue = fatigue.row(f).data();
    out.overloaded = overloaded.row(f).data();
    out.exhausted = exhausted.row(f).data();
    fatigue_step_from_torques(model, sim.strength(), bank, qf, tauf, dt, ws, tau_h,
                              st0.row(f).data(), out);
    torque.row(f) = tau_h.transpose();
  }
  auto bools = [&](const Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& a) {
    py::array_t<bool> b({static_cast<py::ssize_t>(a.rows()), static_cast<py::ssize_t>(a.cols())});
    std::copy(a.data(), a.data() + a.size(), b.mutable_data());
    return b;
  };
  py::array_t<bool> passive(nh);
  for (int h = 0; h < nh; ++h) passive.mutable_data()[h] = sim.strength().passive(h);
  py::dict d;
  d["torque"] = torque;
  d["st0"] = st0;
  d["strength"] = strength;
  d["normalized_torque"] = normalized;
  d["mht"] = mht;
  d["fatigue_factor"] = ff;
  d["recovery_factor"] = rf;
  d["mean_normalized_torque"] = mean;
  d["window"] = window;
  d["mdr"] = mdr;
  d["fatigue"] = fatigue;
  d["overloaded"] = bools(overloaded);
  d["exhausted"] = bools(exhausted);
  d["passive"] = passive;
  return d;
}

}  // namespace

void expose_dynamics(py::module_& m) {
  const auto zero = py::make_tuple(0.0, 0.0, 0.0);
  m.def("inverse_dynamics", &inverse_dynamics_py, py::arg("skeleton"), py::arg("q"), py::arg("qd"),
        py::arg("qdd"), py::arg("loads") = py::list(),
        py::arg("gravity") = py::make_tuple(0.0, 0.0, -9.81), py::arg("supports") = py::list(),
        py::arg("supports_per_frame") = py::none(), py::arg("split") = "resultant",
        py::arg("rest_points") = false, py::arg("root_velocity") = zero,
        py::arg("root_acceleration") = zero, py::arg("root_angular_velocity") = zero,
        py::arg("root_angular_acceleration") = zero,
        "Joint torques with segment accelerations (docs/DYNAMICS.md): q, qd, qdd of shape "
        "(n_dofs,) for one frame or (frames, n_dofs); loads [(bone, point, force)], supports "
        "[(bone, point)] (or supports_per_frame, one list per frame), points at the current "
        "pose (rest_points=False) or in rest armature space attached to their bones; the "
        "root_* motion of the armature frame, (3,) or (frames, 3). Returns a dict: "
        "muscle_torque, ground_force, ground_moment (about the armature origin), "
        "support_shares, support_t, support_t_unclamped, tipping.");
  m.def("smooth_derivatives", &smooth_derivatives_py, py::arg("samples"), py::arg("dt"),
        py::arg("window") = kDefaultSmoothingWindow, py::arg("order") = kDefaultSmoothingOrder,
        "Savitzky-Golay smoothing differentiator (docs/DYNAMICS.md): samples (frames,) or "
        "(frames, channels) spaced dt seconds; window odd >= 5 samples, 2 <= order < window. "
        "Returns a dict of value, velocity (1/s) and acceleration (1/s^2), shaped as samples. "
        "Exact on polynomials of degree <= order; angles must be unwrapped.");
  m.def("static_muscle_torques", &static_muscle_torques_py, py::arg("skeleton"), py::arg("q"),
        py::arg("supports_per_frame"), py::arg("gravity") = py::make_tuple(0.0, 0.0, -9.81),
        py::arg("split") = "resultant",
        "Static muscle torques (MODEL.md 2) over frames, as Simulation.step computes them: q "
        "(frames, n_dofs); supports_per_frame, one list of (bone, point) per frame, points in "
        "rest armature space attached to their bones (carried to each frame's pose). Returns "
        "a dict: muscle_torque (frames, n_dofs), support_t, support_t_unclamped, tipping.");
  m.def("fatigue_from_torques", &fatigue_from_torques_py, py::arg("simulation"), py::arg("q"),
        py::arg("muscle_torque"), py::arg("dt"),
        "Simulation.step's fatigue path (MODEL.md 2-4) over frames, fed with given muscle "
        "torques (e.g. inverse_dynamics' muscle_torque; docs/DYNAMICS.md 6) instead of the "
        "static ones: q and muscle_torque (frames, n_dofs), dt seconds per frame. Per frame "
        "the half-joint split, st0 at the posture q and the fatigue step, passive half-joints "
        "fed no load. Starts from the simulation's fatigue levels with fresh floating-average "
        "histories and uses its strength and per-half-joint fatigue models; the simulation is "
        "not changed. Returns a dict of (frames, n_half_joints) arrays: torque, st0, strength, "
        "normalized_torque, mht, fatigue_factor, recovery_factor, mean_normalized_torque, "
        "window, mdr, fatigue (after each step), overloaded, exhausted; passive "
        "(n_half_joints,).");
}

}  // namespace halfjoint::python
