#pragma once
// Conversions shared by the expose_*.cpp files: Python values to core types, with
// errors that name the argument. No model logic lives here.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "halfjoint/errors.hpp"
#include "halfjoint/skeleton.hpp"

namespace halfjoint::python {

namespace py = pybind11;

// A bone given by index or by name.
inline int to_bone_index(const Skeleton& model, const py::handle& bone, const std::string& what) {
  if (py::isinstance<py::str>(bone)) {
    const int i = model.find_bone(bone.cast<std::string>());
    if (i < 0) throw Error(what + ": unknown bone '" + bone.cast<std::string>() + "'");
    return i;
  }
  if (py::isinstance<py::int_>(bone)) {
    const int i = bone.cast<int>();
    model.check_bone_index(i, what);
    return i;
  }
  throw Error(what + ": a bone is given by index (int) or name (str)");
}

using RowMatrix3X = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

// n 3-vectors as an (n, 3) array.
inline RowMatrix3X stack(const std::vector<Vec3>& vectors) {
  RowMatrix3X out(static_cast<Eigen::Index>(vectors.size()), 3);
  for (size_t i = 0; i < vectors.size(); ++i) {
    out.row(static_cast<Eigen::Index>(i)) = vectors[i].transpose();
  }
  return out;
}

// A 3-vector from any sequence of three numbers.
inline Vec3 to_vec3(const py::handle& value, const std::string& what) {
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
  } catch (const py::error_already_set&) {
    a = {};
  }
  if (!a || a.size() != 3) throw Error(what + ": expected 3 numbers");
  Vec3 v(a.data()[0], a.data()[1], a.data()[2]);
  if (!v.allFinite()) throw Error(what + " must be finite");
  return v;
}

// A 1-D float64 array of exactly n values (n < 0: any length), finite.
inline Eigen::VectorXd to_vector(const py::handle& value, Eigen::Index n, const std::string& what) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
  if (!a || a.ndim() != 1) throw Error(what + ": expected a 1-D array of numbers");
  if (n >= 0 && a.shape(0) != n) {
    throw Error(what + ": expected " + std::to_string(n) + " values, got " +
                std::to_string(a.shape(0)));
  }
  Eigen::VectorXd v = Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) throw Error(what + "[" + std::to_string(i) + "] is not finite");
  }
  return v;
}

}  // namespace halfjoint::python
