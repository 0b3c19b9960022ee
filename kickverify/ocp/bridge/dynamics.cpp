// Joint-space dynamics with casadi::SX: aba, rnea, crba, nonlinear effects, gravity.
// Pinocchio 4 adds model.armature in rnea (tau += armature * a), crba (diagonal of M) and aba
// (the joint's articulated inertia), so all three agree with each other for a model with armature.
#include "bridge.hpp"

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace kickverify_bridge
{
  ::casadi::Function make_aba(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq), v("v", model.nv), tau("tau", model.nv);
    pinocchio::aba(model, data, q.eigen, v.eigen, tau.eigen);
    return ::casadi::Function(
      "aba", {q.sx, v.sx, tau.sx}, {to_sx(data.ddq)}, {"q", "v", "tau"}, {"a"});
  }

  ::casadi::Function make_rnea(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq), v("v", model.nv), a("a", model.nv);
    pinocchio::rnea(model, data, q.eigen, v.eigen, a.eigen);
    return ::casadi::Function("rnea", {q.sx, v.sx, a.sx}, {to_sx(data.tau)}, {"q", "v", "a"}, {"tau"});
  }

  ::casadi::Function make_crba(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq);
    pinocchio::crba(model, data, q.eigen);
    // crba fills the upper triangle only; mirror it so M is the full symmetric matrix.
    ADMatrix M = data.M;
    for (Eigen::Index j = 0; j < model.nv; ++j)
      for (Eigen::Index i = j + 1; i < model.nv; ++i)
        M(i, j) = M(j, i);
    return ::casadi::Function("crba", {q.sx}, {to_sx(M)}, {"q"}, {"M"});
  }

  ::casadi::Function make_bias(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq), v("v", model.nv);
    pinocchio::nonLinearEffects(model, data, q.eigen, v.eigen);
    return ::casadi::Function("bias", {q.sx, v.sx}, {to_sx(data.nle)}, {"q", "v"}, {"b"});
  }

  ::casadi::Function make_gravity(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq);
    pinocchio::computeGeneralizedGravity(model, data, q.eigen);
    return ::casadi::Function("gravity", {q.sx}, {to_sx(data.g)}, {"q"}, {"g"});
  }
} // namespace kickverify_bridge
