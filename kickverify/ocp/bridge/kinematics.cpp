// Kinematics with casadi::SX: frames, centre of mass, centroidal momentum.
#include "bridge.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

#include <stdexcept>

namespace kickverify_bridge
{
  pinocchio::ReferenceFrame reference_frame(int code)
  {
    switch (code)
    {
    case pinocchio::WORLD:
      return pinocchio::WORLD;
    case pinocchio::LOCAL:
      return pinocchio::LOCAL;
    case pinocchio::LOCAL_WORLD_ALIGNED:
      return pinocchio::LOCAL_WORLD_ALIGNED;
    default:
      throw std::invalid_argument(
        "reference frame code " + std::to_string(code)
        + " is not WORLD (0), LOCAL (1) or LOCAL_WORLD_ALIGNED (2)");
    }
  }

  pinocchio::FrameIndex frame_index(const ADModel & model, long frame_id)
  {
    if (frame_id < 0 || static_cast<std::size_t>(frame_id) >= model.frames.size())
      throw std::out_of_range(
        "frame index " + std::to_string(frame_id) + " is outside the model's "
        + std::to_string(model.frames.size()) + " frames");
    return static_cast<pinocchio::FrameIndex>(frame_id);
  }

  std::string function_name(const std::string & prefix, const std::string & frame_name)
  {
    std::string name = prefix + "_";
    for (char c : frame_name)
    {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
      name += ok ? c : '_';
    }
    return name;
  }

  ::casadi::Function make_frame_placement(const ADModel & model, long frame_id)
  {
    const pinocchio::FrameIndex fid = frame_index(model, frame_id);
    ADData data(model);
    SymbolicVector q("q", model.nq);
    pinocchio::forwardKinematics(model, data, q.eigen);
    const auto & oMf = pinocchio::updateFramePlacement(model, data, fid);
    return ::casadi::Function(
      function_name("frame_placement", model.frames[fid].name), {q.sx},
      {to_sx(oMf.translation()), to_sx(oMf.rotation())}, {"q"}, {"p", "R"});
  }

  ::casadi::Function make_frame_velocity(const ADModel & model, long frame_id, int reference)
  {
    const pinocchio::FrameIndex fid = frame_index(model, frame_id);
    const pinocchio::ReferenceFrame rf = reference_frame(reference);
    ADData data(model);
    SymbolicVector q("q", model.nq), v("v", model.nv);
    pinocchio::forwardKinematics(model, data, q.eigen, v.eigen);
    const pinocchio::MotionTpl<SX> m = pinocchio::getFrameVelocity(model, data, fid, rf);
    return ::casadi::Function(
      function_name("frame_velocity", model.frames[fid].name), {q.sx, v.sx},
      {to_sx(m.linear()), to_sx(m.angular())}, {"q", "v"}, {"linear", "angular"});
  }

  ::casadi::Function
  make_frame_acceleration(const ADModel & model, long frame_id, int reference, bool classical)
  {
    const pinocchio::FrameIndex fid = frame_index(model, frame_id);
    const pinocchio::ReferenceFrame rf = reference_frame(reference);
    ADData data(model);
    SymbolicVector q("q", model.nq), v("v", model.nv), a("a", model.nv);
    pinocchio::forwardKinematics(model, data, q.eigen, v.eigen, a.eigen);
    const pinocchio::MotionTpl<SX> m =
      classical ? pinocchio::getFrameClassicalAcceleration(model, data, fid, rf)
                : pinocchio::getFrameAcceleration(model, data, fid, rf);
    return ::casadi::Function(
      function_name(
        classical ? "frame_classical_acceleration" : "frame_acceleration", model.frames[fid].name),
      {q.sx, v.sx, a.sx}, {to_sx(m.linear()), to_sx(m.angular())}, {"q", "v", "a"},
      {"linear", "angular"});
  }

  ::casadi::Function make_frame_jacobian(const ADModel & model, long frame_id, int reference)
  {
    const pinocchio::FrameIndex fid = frame_index(model, frame_id);
    const pinocchio::ReferenceFrame rf = reference_frame(reference);
    ADData data(model);
    SymbolicVector q("q", model.nq);
    ADData::Matrix6x J(6, model.nv);
    J.setZero();
    pinocchio::computeFrameJacobian(model, data, q.eigen, fid, rf, J);
    return ::casadi::Function(
      function_name("frame_jacobian", model.frames[fid].name), {q.sx}, {to_sx(J)}, {"q"}, {"J"});
  }

  ::casadi::Function make_com(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq);
    pinocchio::centerOfMass(model, data, q.eigen);
    return ::casadi::Function("com", {q.sx}, {to_sx(data.com[0])}, {"q"}, {"com"});
  }

  ::casadi::Function make_com_jacobian(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq);
    pinocchio::jacobianCenterOfMass(model, data, q.eigen);
    return ::casadi::Function("com_jacobian", {q.sx}, {to_sx(data.Jcom)}, {"q"}, {"J"});
  }

  ::casadi::Function make_centroidal_momentum(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq), v("v", model.nv);
    const auto & hg = pinocchio::computeCentroidalMomentum(model, data, q.eigen, v.eigen);
    return ::casadi::Function(
      "centroidal_momentum", {q.sx, v.sx}, {to_sx(hg.linear()), to_sx(hg.angular())}, {"q", "v"},
      {"linear", "angular"});
  }

  ::casadi::Function make_centroidal_map(const ADModel & model)
  {
    ADData data(model);
    SymbolicVector q("q", model.nq);
    // ccrba uses v only for data.hg; the map Ag itself depends on q alone.
    const ADVector v = ADVector::Zero(model.nv);
    pinocchio::ccrba(model, data, q.eigen, v);
    return ::casadi::Function("centroidal_map", {q.sx}, {to_sx(data.Ag)}, {"q"}, {"Ag"});
  }
} // namespace kickverify_bridge
