// Pinocchio -> CasADi bridge: shared declarations of the three translation units.
//
// Pinocchio's algorithms are templates on the scalar type; instantiated with casadi::SX they
// record the expression graph of the algorithm, which becomes a casadi::Function. This is what
// conda-forge's `pinocchio.casadi` does; the PyPI `pin` wheel ships the headers but not the module.
//
// The translation units are split so that the heavy template instantiations compile in parallel:
//   dynamics.cpp    aba, rnea, crba, nonlinear effects, generalized gravity
//   kinematics.cpp  frame placement / velocity / acceleration / Jacobian, centre of mass, centroidal
//   module.cpp      the Python module: model loading (text serialisation), cast, versions
#pragma once

// Must come before any other Pinocchio header: it declares the casadi::SX scalar traits.
#include <pinocchio/autodiff/casadi.hpp>

#include <pinocchio/multibody.hpp>

#include <string>

namespace kickverify_bridge
{
  using SX = ::casadi::SX;
  using ADModel = pinocchio::ModelTpl<SX>;
  using ADData = pinocchio::DataTpl<SX>;
  using ADVector = Eigen::Matrix<SX, Eigen::Dynamic, 1>;
  using ADMatrix = Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic>;

  /// A symbolic column `name` of size n, both as a CasADi SX (function input) and as an Eigen
  /// vector of its elements (argument of the Pinocchio algorithm).
  struct SymbolicVector
  {
    SX sx;
    ADVector eigen;

    SymbolicVector(const std::string & name, Eigen::Index n)
    : sx(SX::sym(name, static_cast<casadi_int>(n)))
    , eigen(n)
    {
      for (Eigen::Index i = 0; i < n; ++i)
        eigen[i] = sx(static_cast<casadi_int>(i));
    }
  };

  /// Dense SX matrix holding the entries of an Eigen expression (structural zeros become 0).
  template<typename Derived>
  SX to_sx(const Eigen::MatrixBase<Derived> & m)
  {
    SX out = SX::zeros(static_cast<casadi_int>(m.rows()), static_cast<casadi_int>(m.cols()));
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      for (Eigen::Index i = 0; i < m.rows(); ++i)
        out(static_cast<casadi_int>(i), static_cast<casadi_int>(j)) = m(i, j);
    return out;
  }

  /// Checks a reference-frame code coming from Python (WORLD=0, LOCAL=1, LOCAL_WORLD_ALIGNED=2).
  pinocchio::ReferenceFrame reference_frame(int code);

  /// Checks a frame index coming from Python.
  pinocchio::FrameIndex frame_index(const ADModel & model, long frame_id);

  /// A valid CasADi function name made from `prefix` and an arbitrary frame name.
  std::string function_name(const std::string & prefix, const std::string & frame_name);

  // dynamics.cpp
  ::casadi::Function make_aba(const ADModel & model);
  ::casadi::Function make_rnea(const ADModel & model);
  ::casadi::Function make_crba(const ADModel & model);
  ::casadi::Function make_bias(const ADModel & model);
  ::casadi::Function make_gravity(const ADModel & model);

  // kinematics.cpp
  ::casadi::Function make_frame_placement(const ADModel & model, long frame_id);
  ::casadi::Function make_frame_velocity(const ADModel & model, long frame_id, int reference);
  ::casadi::Function
  make_frame_acceleration(const ADModel & model, long frame_id, int reference, bool classical);
  ::casadi::Function make_frame_jacobian(const ADModel & model, long frame_id, int reference);
  ::casadi::Function make_com(const ADModel & model);
  ::casadi::Function make_com_jacobian(const ADModel & model);
  ::casadi::Function make_centroidal_momentum(const ADModel & model);
  ::casadi::Function make_centroidal_map(const ADModel & model);
} // namespace kickverify_bridge
