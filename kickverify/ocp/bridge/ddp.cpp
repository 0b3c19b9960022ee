// The Python module kickverify.ocp._ddp: box-constrained feasibility-driven DDP for the
// least-squares OCP of a fixed-base leg (kickverify/ocp/ddp.py has the equations and the NumPy
// implementation of the very same steps; tests/test_ocp_ddp.py checks that both agree).
//
// Pinocchio's double-precision algorithms give the analytic derivatives: computeABADerivatives
// (∂a/∂q, ∂a/∂v, M⁻¹) for the symplectic Euler step, getFrameJacobian and
// getFrameVelocityDerivatives for the terminal residuals. The model crosses from Python as its
// text serialisation (Model.saveToString()), as for the bridge.
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames-derivatives.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace py = pybind11;

namespace
{
  using Eigen::MatrixXd;
  using Eigen::VectorXd;

  // the constants of kickverify/ocp/ddp.py
  constexpr double kAccept = 0.1;
  constexpr double kAcceptRise = 2.0;
  constexpr int kAlphas = 11;
  constexpr double kRegMin = 1e-9, kRegMax = 1e9, kRegFactor = 10.0;
  constexpr double kStepLong = 0.5, kStepShort = 0.01;
  constexpr int kQpMaxIter = 100;

  /// min ½ xᵀHx + gᵀx over lb ≤ x ≤ ub by projected Newton from x0 (ddp.box_qp); false if H on
  /// the free set is not positive definite. `free` marks the free controls at the solution.
  template <typename Mat, typename Vec>
  bool box_qp(const Mat & H, const Vec & g, const Vec & lb, const Vec & ub, Vec & x, std::vector<int> & free_idx)
  {
    const Eigen::Index n = g.size();
    x = x.cwiseMax(lb).cwiseMin(ub);
    Vec grad(n), step(n), xn(n);
    for (int it = 0; it < kQpMaxIter; ++it)
    {
      grad.noalias() = H * x;
      grad += g;
      free_idx.clear();
      for (Eigen::Index i = 0; i < n; ++i)
      {
        const bool clamped = (x[i] <= lb[i] && grad[i] > 0) || (x[i] >= ub[i] && grad[i] < 0);
        if (!clamped)
          free_idx.push_back(static_cast<int>(i));
      }
      const Eigen::Index nf = static_cast<Eigen::Index>(free_idx.size());
      if (nf == 0)
        break;
      MatrixXd Hff(nf, nf);
      VectorXd gf(nf);
      for (Eigen::Index a = 0; a < nf; ++a)
      {
        gf[a] = grad[free_idx[a]];
        for (Eigen::Index b = 0; b < nf; ++b)
          Hff(a, b) = H(free_idx[a], free_idx[b]);
      }
      Eigen::LLT<MatrixXd> llt(Hff);
      if (llt.info() != Eigen::Success)
        return false;
      const VectorXd sf = -llt.solve(gf);
      step.setZero();
      for (Eigen::Index a = 0; a < nf; ++a)
        step[free_idx[a]] = sf[a];
      if (step.cwiseAbs().maxCoeff() < 1e-14)
        break;
      const double f0 = 0.5 * x.dot(H * x) + g.dot(x);
      double alpha = 1.0;
      bool moved = false;
      while (alpha > 1e-10)
      {
        xn = (x + alpha * step).cwiseMax(lb).cwiseMin(ub);
        const double fn = 0.5 * xn.dot(H * xn) + g.dot(xn);
        if (fn - f0 <= 0.1 * grad.dot(xn - x))
        {
          x = xn;
          moved = true;
          break;
        }
        alpha *= 0.5;
      }
      if (!moved)
        break;
    }
    return true;
  }

  struct Settings
  {
    long frame_id;
    double dt;
    int N;
    VectorXd x0, x_ref, u_lb, u_ub;
    double w_x, w_u, w_p, w_v;
    VectorXd p_target, v_target;
  };

  /// The solver for a model of n one-dimensional joints, on dynamic-size matrices. A fixed-size
  /// copy for the six-joint leg (Eigen's unrolled products) solved the shared G1 problem no faster
  /// (7.8 against 8.0 ms, the same iterates to the last bit) and took 200 s of the module's 330 s
  /// compile, so there is none (bench/bench_bridge_build.md).
  class Solver
  {
    using VecQ = VectorXd;
    using VecX = VectorXd;
    using MatXX = MatrixXd;
    using MatXU = MatrixXd;
    using MatUX = MatrixXd;
    using MatUU = MatrixXd;
    using Mat3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;

  public:
    Solver(pinocchio::Model && model, const Settings & st)
    : model_(std::move(model)), dt_(st.dt), N_(st.N), wx_(st.w_x), wu_(st.w_u), wp_(st.w_p), wv_(st.w_v)
    {
      n_ = model_.nq;
      nx_ = 2 * n_;
      fid_ = static_cast<pinocchio::FrameIndex>(st.frame_id);
      data_ = pinocchio::Data(model_);
      x0_ = st.x0;
      xref_ = st.x_ref;
      lb_ = st.u_lb;
      ub_ = st.u_ub;
      pt_ = st.p_target;
      vt_ = st.v_target;
      Fx_.assign(N_, MatXX::Zero(nx_, nx_));
      Fu_.assign(N_, MatXU::Zero(nx_, n_));
      k_.assign(N_, VecQ::Zero(n_));
      K_.assign(N_, MatUX::Zero(n_, nx_));
      fs_.assign(N_ + 1, VecX::Zero(nx_));
      xs_.assign(N_ + 1, VecX::Zero(nx_));
      xt_.assign(N_ + 1, VecX::Zero(nx_));
      us_.assign(N_, VecQ::Zero(n_));
      ut_.assign(N_, VecQ::Zero(n_));
      J6_ = MatrixXd::Zero(6, n_);
      dq6_ = MatrixXd::Zero(6, n_);
      dv6_ = MatrixXd::Zero(6, n_);
      Lx_T_ = VecX::Zero(nx_);
      Lxx_T_ = MatXX::Zero(nx_, nx_);
      Vxx_ = MatXX::Zero(nx_, nx_);
      VxxFx_ = MatXX::Zero(nx_, nx_);
      Qxx_ = MatXX::Zero(nx_, nx_);
      KQ_ = MatXX::Zero(nx_, nx_);
      VxxFu_ = MatXU::Zero(nx_, n_);
      Quu_ = MatUU::Zero(n_, n_);
      Qux_ = MatUX::Zero(n_, nx_);
      QuuK_ = MatUX::Zero(n_, nx_);
      Vx_ = VecX::Zero(nx_);
      Qx_ = VecX::Zero(nx_);
      dx_ = VecX::Zero(nx_);
      next_ = VecX::Zero(nx_);
      Qu_ = VecQ::Zero(n_);
      kk_ = VecQ::Zero(n_);
      Quuk_ = VecQ::Zero(n_);
      du_lb_ = VecQ::Zero(n_);
      du_ub_ = VecQ::Zero(n_);
      a_ = VecQ::Zero(n_);
      llt_ = Eigen::LLT<MatUU>(n_);
    }

    py::dict solve(const MatrixXd & xs_in, const MatrixXd & us_in, int max_iter, double th_stop)
    {
      if (xs_in.rows() != N_ + 1 || xs_in.cols() != nx_ || us_in.rows() != N_ || us_in.cols() != n_)
        throw std::invalid_argument("BoxFDDP.solve: xs must be (N + 1) x nx and us N x nu");
      for (int k = 0; k <= N_; ++k)
        xs_[k] = xs_in.row(k).transpose();
      for (int k = 0; k < N_; ++k)
        us_[k] = us_in.row(k).transpose().cwiseMax(lb_).cwiseMin(ub_);
      double cost = gaps_and_cost(xs_, us_);
      bool feasible = false;
      double mu = kRegMin, stop = std::numeric_limits<double>::infinity();
      bool converged = false;
      int it = 0;
      std::vector<std::tuple<double, double, double>> history;
      for (auto & kk : k_)
        kk.setZero();
      for (it = 1; it <= max_iter; ++it)
      {
        for (int k = 0; k < N_; ++k)
          step_derivatives(xs_[k], us_[k], Fx_[k], Fu_[k]);
        terminal(xs_[N_], true);
        double d1 = 0, d2 = 0;
        bool failed = false;
        while (!backward(mu, feasible, d1, d2))
        {
          mu = std::min(mu * kRegFactor, kRegMax);
          if (mu >= kRegMax)
          {
            failed = true;
            break;
          }
        }
        if (failed)
          break;
        stop = std::abs(d1 + 0.5 * d2);
        if (feasible && stop < th_stop)
        {
          converged = true;
          break;
        }
        double alpha = 1.0, cost_try = 0.0;
        bool accepted = false;
        for (int a = 0; a < kAlphas; ++a, alpha *= 0.5)
        {
          cost_try = forward(alpha, feasible);
          if (!std::isfinite(cost_try))
            continue;
          const double predicted = alpha * d1 + 0.5 * alpha * alpha * d2;
          const double change = cost_try - cost;
          if (predicted < 0.0 ? change <= kAccept * predicted : change <= kAcceptRise * predicted)
          {
            accepted = true;
            break;
          }
        }
        if (!accepted)
        {
          mu = std::min(mu * kRegFactor, kRegMax);
          history.emplace_back(cost, 0.0, mu);
          if (mu >= kRegMax)
            break;
          continue;
        }
        std::swap(xs_, xt_);
        std::swap(us_, ut_);
        cost = cost_try;
        feasible = feasible || alpha == 1.0;
        if (!feasible)
          gaps_and_cost(xs_, us_);
        else
          for (auto & f : fs_)
            f.setZero();
        if (alpha > kStepLong)
          mu = std::max(mu / kRegFactor, kRegMin);
        if (alpha <= kStepShort)
          mu = std::min(mu * kRegFactor, kRegMax);
        history.emplace_back(cost, alpha, mu);
      }
      MatrixXd X(N_ + 1, nx_), U(N_, n_);
      for (int k = 0; k <= N_; ++k)
        X.row(k) = xs_[k].transpose();
      for (int k = 0; k < N_; ++k)
        U.row(k) = us_[k].transpose();
      py::dict out;
      out["xs"] = X;
      out["us"] = U;
      out["cost"] = cost;
      out["iterations"] = std::min(it, max_iter);
      out["converged"] = converged;
      out["stop"] = stop;
      out["history"] = history;
      return out;
    }

    VectorXd py_step(const VectorXd & x, const VectorXd & u)
    {
      VecX out = VecX::Zero(nx_);
      step(VecX(x), VecQ(u), out);
      return out;
    }
    std::tuple<MatrixXd, MatrixXd> py_step_derivatives(const VectorXd & x, const VectorXd & u)
    {
      MatXX Fx = MatXX::Zero(nx_, nx_);
      MatXU Fu = MatXU::Zero(nx_, n_);
      step_derivatives(VecX(x), VecQ(u), Fx, Fu);
      return {MatrixXd(Fx), MatrixXd(Fu)};
    }
    std::tuple<double, VectorXd, MatrixXd> py_terminal(const VectorXd & x)
    {
      const double c = terminal(VecX(x), true);
      return {c, VectorXd(Lx_T_), MatrixXd(Lxx_T_)};
    }

  private:
    pinocchio::Model model_;
    pinocchio::Data data_;
    pinocchio::FrameIndex fid_ = 0;
    double dt_;
    int N_;
    Eigen::Index n_ = 0, nx_ = 0;
    VecX x0_, xref_;
    VecQ lb_, ub_;
    double wx_, wu_, wp_, wv_;
    Eigen::Vector3d pt_, vt_;
    std::vector<MatXX> Fx_;
    std::vector<MatXU> Fu_;
    std::vector<MatUX> K_;
    std::vector<VecQ> k_, us_, ut_;
    std::vector<VecX> fs_, xs_, xt_;
    VecX Lx_T_;
    MatXX Lxx_T_;
    MatrixXd J6_, dq6_, dv6_;
    // the backward and forward passes' work, allocated once
    MatXX Vxx_, VxxFx_, Qxx_, KQ_;
    MatXU VxxFu_;
    MatUU Quu_;
    MatUX Qux_, QuuK_;
    VecX Vx_, Qx_, dx_, next_;
    VecQ Qu_, kk_, Quuk_, du_lb_, du_ub_, a_;
    Eigen::LLT<MatUU> llt_;
    std::vector<int> free_idx_;

    void step(const VecX & x, const VecQ & u, VecX & out)
    {
      pinocchio::aba(model_, data_, x.head(n_), x.tail(n_), u);
      out.tail(n_) = x.tail(n_) + dt_ * data_.ddq;
      out.head(n_) = x.head(n_) + dt_ * out.tail(n_);
    }

    void step_derivatives(const VecX & x, const VecQ & u, MatXX & Fx, MatXU & Fu)
    {
      pinocchio::computeABADerivatives(model_, data_, x.head(n_), x.tail(n_), u);
      data_.Minv.template triangularView<Eigen::StrictlyLower>() = data_.Minv.transpose();
      const double dt2 = dt_ * dt_;
      Fx.topLeftCorner(n_, n_) = dt2 * data_.ddq_dq;
      Fx.topLeftCorner(n_, n_).diagonal().array() += 1.0;
      Fx.topRightCorner(n_, n_) = dt2 * data_.ddq_dv;
      Fx.topRightCorner(n_, n_).diagonal().array() += dt_;
      Fx.bottomLeftCorner(n_, n_) = dt_ * data_.ddq_dq;
      Fx.bottomRightCorner(n_, n_) = dt_ * data_.ddq_dv;
      Fx.bottomRightCorner(n_, n_).diagonal().array() += 1.0;
      Fu.topRows(n_) = dt2 * data_.Minv;
      Fu.bottomRows(n_) = dt_ * data_.Minv;
    }

    double running_cost(const VecX & x, const VecQ & u) const
    {
      return dt_ * 0.5 * (wx_ * (x - xref_).squaredNorm() + wu_ * u.squaredNorm());
    }

    double terminal(const VecX & x, bool derivatives)
    {
      const auto q = x.head(n_);
      const auto v = x.tail(n_);
      pinocchio::forwardKinematics(model_, data_, q, v);
      pinocchio::updateFramePlacement(model_, data_, fid_);
      const Eigen::Vector3d rp = data_.oMf[fid_].translation() - pt_;
      const Eigen::Vector3d rv =
        pinocchio::getFrameVelocity(model_, data_, fid_, pinocchio::LOCAL_WORLD_ALIGNED).linear() - vt_;
      const double cost = 0.5 * (wp_ * rp.squaredNorm() + wv_ * rv.squaredNorm());
      if (!derivatives)
        return cost;
      pinocchio::computeJointJacobians(model_, data_, q);
      J6_.setZero();
      pinocchio::getFrameJacobian(model_, data_, fid_, pinocchio::LOCAL_WORLD_ALIGNED, J6_);
      pinocchio::computeForwardKinematicsDerivatives(model_, data_, q, v, VectorXd::Zero(n_));
      dq6_.setZero();
      dv6_.setZero();
      pinocchio::getFrameVelocityDerivatives(model_, data_, fid_, pinocchio::LOCAL_WORLD_ALIGNED, dq6_, dv6_);
      Mat3X Rp = Mat3X::Zero(3, nx_), Rv = Mat3X::Zero(3, nx_);
      Rp.leftCols(n_) = J6_.topRows(3);
      // Pinocchio's LOCAL_WORLD_ALIGNED ∂v/∂q lacks the turn of the frame's axes: the derivative of
      // the origin's linear velocity in world axes is that plus ω × J_lin (ω = J_ang v; ddp.py)
      const Eigen::Vector3d omega = J6_.bottomRows(3) * v;
      Rv.leftCols(n_) = dq6_.topRows(3);
      for (Eigen::Index j = 0; j < n_; ++j)
        Rv.col(j) += omega.cross(Eigen::Vector3d(J6_.template block<3, 1>(0, j)));
      Rv.rightCols(n_) = dv6_.topRows(3);
      Lx_T_.noalias() = wp_ * Rp.transpose() * rp;
      Lx_T_.noalias() += wv_ * Rv.transpose() * rv;
      Lxx_T_.noalias() = wp_ * Rp.transpose() * Rp;
      Lxx_T_.noalias() += wv_ * Rv.transpose() * Rv;
      return cost;
    }

    double gaps_and_cost(const std::vector<VecX> & xs, const std::vector<VecQ> & us)
    {
      fs_[0] = x0_ - xs[0];
      double cost = 0.0;
      for (int k = 0; k < N_; ++k)
      {
        step(xs[k], us[k], next_);
        fs_[k + 1] = next_ - xs[k + 1];
        cost += running_cost(xs[k], us[k]);
      }
      return cost + terminal(xs[N_], false);
    }

    bool backward(double mu, bool feasible, double & d1, double & d2)
    {
      MatXX & Vxx = Vxx_;
      VecX & Vx = Vx_;
      Vxx = Lxx_T_;
      Vx = Lx_T_;
      Vx.noalias() += Vxx * fs_[N_];
      d1 = d2 = 0.0;
      for (int k = N_ - 1; k >= 0; --k)
      {
        const MatXX & Fx = Fx_[k];
        const MatXU & Fu = Fu_[k];
        VxxFx_.noalias() = Vxx * Fx;
        VxxFu_.noalias() = Vxx * Fu;
        Qx_.noalias() = Fx.transpose() * Vx;
        Qx_ += dt_ * wx_ * (xs_[k] - xref_);
        Qu_.noalias() = Fu.transpose() * Vx;
        Qu_ += dt_ * wu_ * us_[k];
        Qxx_.noalias() = Fx.transpose() * VxxFx_;
        Qxx_.diagonal().array() += dt_ * wx_ + mu;
        Quu_.noalias() = Fu.transpose() * VxxFu_;
        Quu_.diagonal().array() += dt_ * wu_ + mu;
        Qux_.noalias() = Fu.transpose() * VxxFx_;
        llt_.compute(Quu_);
        if (llt_.info() != Eigen::Success)
          return false;
        MatUX & K = K_[k];
        kk_ = -llt_.solve(Qu_);
        bool interior = true;
        if (feasible)
        {
          du_lb_ = lb_ - us_[k];
          du_ub_ = ub_ - us_[k];
          interior = ((kk_.array() >= du_lb_.array()) && (kk_.array() <= du_ub_.array())).all();
        }
        if (interior)
        {  // the unconstrained step: the box-QP's own solution when it lies inside the box
          K.noalias() = -llt_.solve(Qux_);
        }
        else
        {  // the box-QP step, feedback on the free controls
          kk_ = k_[k];
          if (!box_qp(Quu_, Qu_, du_lb_, du_ub_, kk_, free_idx_))
            return false;
          K.setZero();
          const Eigen::Index nf = static_cast<Eigen::Index>(free_idx_.size());
          if (nf > 0)
          {
            MatrixXd Hff(nf, nf), Qf(nf, nx_);
            for (Eigen::Index a = 0; a < nf; ++a)
            {
              Qf.row(a) = Qux_.row(free_idx_[a]);
              for (Eigen::Index b = 0; b < nf; ++b)
                Hff(a, b) = Quu_(free_idx_[a], free_idx_[b]);
            }
            Eigen::LLT<MatrixXd> llt(Hff);
            if (llt.info() != Eigen::Success)
              return false;
            const MatrixXd Kf = -llt.solve(Qf);
            for (Eigen::Index a = 0; a < nf; ++a)
              K.row(free_idx_[a]) = Kf.row(a);
          }
        }
        k_[k] = kk_;
        Quuk_.noalias() = Quu_ * kk_;
        d1 += Qu_.dot(kk_);
        d2 += kk_.dot(Quuk_);
        // V_x = Q_x + Kᵀ (Q_uu k + Q_u) + Q_uxᵀ k, V_xx = Q_xx + Kᵀ (Q_uu K + Q_ux) + Q_uxᵀ K
        Vx = Qx_;
        Quuk_ += Qu_;
        Vx.noalias() += K.transpose() * Quuk_;
        Vx.noalias() += Qux_.transpose() * kk_;
        QuuK_.noalias() = Quu_ * K;
        QuuK_ += Qux_;
        Vxx = Qxx_;
        Vxx.noalias() += K.transpose() * QuuK_;
        KQ_.noalias() = Qux_.transpose() * K;
        Vxx += KQ_;
        for (Eigen::Index i = 0; i < nx_; ++i)  // symmetrise in place
          for (Eigen::Index j = i + 1; j < nx_; ++j)
          {
            const double m = 0.5 * (Vxx(i, j) + Vxx(j, i));
            Vxx(i, j) = Vxx(j, i) = m;
          }
        Vx.noalias() += Vxx * fs_[k];
      }
      return true;
    }

    double forward(double alpha, bool feasible)
    {
      const bool closed = feasible || alpha == 1.0;
      if (closed)
        xt_[0] = x0_;
      else
        xt_[0] = xs_[0] + alpha * fs_[0];
      double cost = 0.0;
      for (int k = 0; k < N_; ++k)
      {
        dx_ = xt_[k] - xs_[k];
        ut_[k] = us_[k] + alpha * k_[k];
        ut_[k].noalias() += K_[k] * dx_;
        ut_[k] = ut_[k].cwiseMax(lb_).cwiseMin(ub_);
        cost += running_cost(xt_[k], ut_[k]);
        step(xt_[k], ut_[k], next_);
        if (closed)
          xt_[k + 1] = next_;
        else
          xt_[k + 1] = next_ - (1.0 - alpha) * fs_[k + 1];
        if (!xt_[k + 1].allFinite())
          return std::numeric_limits<double>::infinity();
      }
      return cost + terminal(xt_[N_], false);
    }
  };

  class BoxFDDP
  {
  public:
    BoxFDDP(const std::string & model_text, long frame_id, double dt, int N, const VectorXd & x0,
            const VectorXd & x_ref, const VectorXd & u_lb, const VectorXd & u_ub, double w_x, double w_u,
            double w_p, double w_v, const VectorXd & p_target, const VectorXd & v_target)
    {
      pinocchio::Model model;
      try
      {
        model.loadFromString(model_text);
      }
      catch (const std::exception & e)
      {
        throw std::invalid_argument(std::string("cannot read the Pinocchio model text: ") + e.what());
      }
      if (model.nq != model.nv)
        throw std::invalid_argument("BoxFDDP needs one-dimensional joints (nq = nv)");
      if (frame_id < 0 || frame_id >= static_cast<long>(model.nframes))
        throw std::invalid_argument("frame_id is not a frame of the model");
      const Eigen::Index n = model.nq;
      if (x0.size() != 2 * n || x_ref.size() != 2 * n || u_lb.size() != n || u_ub.size() != n || p_target.size() != 3
          || v_target.size() != 3 || N < 1 || !(dt > 0))
        throw std::invalid_argument("BoxFDDP: a vector has the wrong size, or N < 1, or dt <= 0");
      const Settings st{frame_id, dt, N, x0, x_ref, u_lb, u_ub, w_x, w_u, w_p, w_v, p_target, v_target};
      impl_ = std::make_unique<Solver>(std::move(model), st);
    }

    py::dict solve(const MatrixXd & xs, const MatrixXd & us, int max_iter, double th_stop)
    {
      return impl_->solve(xs, us, max_iter, th_stop);
    }
    VectorXd step(const VectorXd & x, const VectorXd & u)
    {
      return impl_->py_step(x, u);
    }
    std::tuple<MatrixXd, MatrixXd> step_derivatives(const VectorXd & x, const VectorXd & u)
    {
      return impl_->py_step_derivatives(x, u);
    }
    std::tuple<double, VectorXd, MatrixXd> terminal(const VectorXd & x)
    {
      return impl_->py_terminal(x);
    }

  private:
    std::unique_ptr<Solver> impl_;
  };
} // namespace

PYBIND11_MODULE(_ddp, m)
{
  m.doc() = "Box-constrained FDDP over Pinocchio's analytic derivatives (kickverify.ocp.ddp).";
  py::class_<BoxFDDP>(m, "BoxFDDP")
    .def(py::init<const std::string &, long, double, int, const VectorXd &, const VectorXd &, const VectorXd &,
                  const VectorXd &, double, double, double, double, const VectorXd &, const VectorXd &>(),
         py::arg("model_text"), py::arg("frame_id"), py::arg("dt"), py::arg("N"), py::arg("x0"), py::arg("x_ref"),
         py::arg("u_lb"), py::arg("u_ub"), py::arg("w_x"), py::arg("w_u"), py::arg("w_p"), py::arg("w_v"),
         py::arg("p_target"), py::arg("v_target"))
    .def("solve", &BoxFDDP::solve, py::arg("xs"), py::arg("us"), py::arg("max_iter"), py::arg("th_stop"))
    .def("step", &BoxFDDP::step)
    .def("step_derivatives", &BoxFDDP::step_derivatives)
    .def("terminal", &BoxFDDP::terminal);
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
}
