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

 private:
  const DipoleCoupling* coupling_;
};

}  // namespace magbrush

namespace Eigen::internal {
template <typename Rhs>
struct generic_product_impl<magbrush::DipoleOperator, Rhs, SparseShape, DenseShape,
                            GemvProduct>
    : generic_product_impl_base<magbrush::DipoleOperator, Rhs,
                                generic_product_impl<magbrush::DipoleOperator, Rhs>> {
  using Scalar = typename Product<magbrush::DipoleOperator, Rhs>::Scalar;

  // dst += alpha * S rhs
  template <typename Dest>
  static void scaleAndAddTo(Dest& dst, const magbrush::DipoleOperator& lhs, const Rhs& rhs,
                            const Scalar& alpha) {
    const Eigen::VectorXd x = rhs;
    Eigen::VectorXd y(x.size());
    lhs.coupling().apply(x.data(), y.data());
    dst.noalias() += alpha * y;
  }
};
}  // namespace Eigen::internal
