// DipoleOperator: DipoleCoupling's S = I - K as a matrix-free Eigen operator, so that Eigen's
// ConjugateGradient and BiCGSTAB run on it without assembling a sparse matrix (the pattern of
// Eigen's "matrix-free solvers" documentation page).
//
//   DipoleOperator op(coupling);
//   Eigen::ConjugateGradient<DipoleOperator, Eigen::Lower | Eigen::Upper,
//                            Eigen::IdentityPreconditioner> cg;
//   cg.compute(op);
//   y = cg.solveWithGuess(b, y0);
//
// The diagonal of S is exactly 1, so the identity preconditioner is the Jacobi preconditioner.
#pragma once

#include <Eigen/Core>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <type_traits>

#include "magnetics/dipole_coupling.h"

namespace magbrush {
class DipoleOperator;
}

namespace Eigen::internal {
template <>
struct traits<magbrush::DipoleOperator>
    : public Eigen::internal::traits<Eigen::SparseMatrix<double>> {};
}  // namespace Eigen::internal

namespace magbrush {

class DipoleOperator : public Eigen::EigenBase<DipoleOperator> {
 public:
  using Scalar = double;
  using RealScalar = double;
  using StorageIndex = int;
  enum {
    ColsAtCompileTime = Eigen::Dynamic,
    MaxColsAtCompileTime = Eigen::Dynamic,
    IsRowMajor = false
  };

  // REQUIRES: coupling outlives the operator and is not rebuilt while it is used.
  explicit DipoleOperator(const DipoleCoupling& coupling) : coupling_(&coupling) {}

  Eigen::Index rows() const { return static_cast<Eigen::Index>(3 * coupling_->size()); }
  Eigen::Index cols() const { return rows(); }

  template <typename Rhs>
  Eigen::Product<DipoleOperator, Rhs, Eigen::AliasFreeProduct> operator*(
      const Eigen::MatrixBase<Rhs>& x) const {
    return Eigen::Product<DipoleOperator, Rhs, Eigen::AliasFreeProduct>(*this, x.derived());
  }

  const DipoleCoupling& coupling() const { return *coupling_; }
  Eigen::VectorXd& scratch() const { return scratch_; }

 private:
  const DipoleCoupling* coupling_;
  mutable Eigen::VectorXd scratch_;
};

}  // namespace magbrush

namespace Eigen::internal {
template <typename Rhs>
struct generic_product_impl<magbrush::DipoleOperator, Rhs, SparseShape, DenseShape, GemvProduct>
    : generic_product_impl_base<magbrush::DipoleOperator, Rhs,
                                generic_product_impl<magbrush::DipoleOperator, Rhs>> {
  using Scalar = typename Product<magbrush::DipoleOperator, Rhs>::Scalar;

  // dst += alpha * S rhs. Eigen's CG and BiCGSTAB pass plain vectors: no copy of rhs then,
  // and the product goes to the operator's scratch vector (no allocation per iteration).
  template <typename Dest>
  static void scaleAndAddTo(Dest& dst, const magbrush::DipoleOperator& lhs, const Rhs& rhs,
                            const Scalar& alpha) {
    Eigen::VectorXd& y = lhs.scratch();
    y.resize(rhs.size());
    if constexpr (std::is_same_v<std::decay_t<Rhs>, Eigen::VectorXd>) {
      lhs.coupling().apply(rhs.data(), y.data());
    } else {
      const Eigen::VectorXd x = rhs;
      lhs.coupling().apply(x.data(), y.data());
    }
    dst.noalias() += alpha * y;
  }
};
}  // namespace Eigen::internal
