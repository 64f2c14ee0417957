// Eigen members that many of core's, correction's and rig_sim's sources use, declared as
// instantiated elsewhere (extern template): core/eigen_instances.cpp compiles them once, and
// the sources that see this header call that copy instead of compiling their own.
//
// Only members that are not inline are listed (an inline member is compiled where it is used
// either way); the arithmetic is the same code, called instead of inlined, so results are the
// same bit for bit. The header reaches the sources through core's and the tests' precompiled
// headers; a build without precompiled headers (the instrumented build) compiles the members
// where they are used, as before. Measured in docs/performance.md, "Build".
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

// The members, each as `PREFIX template ...;`: this header declares them with PREFIX extern,
// core/eigen_instances.cpp defines them with an empty PREFIX (a source may see both: it includes
// this header through core's precompiled header too).
//
// The matrix-vector kernels y += alpha A x, A column- or row-major, where Eigen's products of a
// dynamic-size matrix and a vector and the Householder updates end; then the blocked Householder
// updates of the QR decompositions (T of Q = I - V T V^T, then Q A).
#define RIGLOOP_EIGEN_GEMV(PREFIX, Scalar, LhsOrder, RhsOrder, ConjLhs)                           \
  PREFIX template void Eigen::internal::general_matrix_vector_product<                            \
      Eigen::Index, Scalar,                                                                       \
      Eigen::internal::const_blas_data_mapper<Scalar, Eigen::Index, LhsOrder>, LhsOrder, ConjLhs, \
      Scalar, Eigen::internal::const_blas_data_mapper<Scalar, Eigen::Index, RhsOrder>, false,     \
      0>::run(Eigen::Index, Eigen::Index,                                                         \
              const Eigen::internal::const_blas_data_mapper<Scalar, Eigen::Index, LhsOrder>&,     \
              const Eigen::internal::const_blas_data_mapper<Scalar, Eigen::Index, RhsOrder>&,     \
              Scalar*, Eigen::Index, Scalar)

#define RIGLOOP_EIGEN_MEMBERS(PREFIX)                                                              \
  PREFIX template void Eigen::ColPivHouseholderQR<Eigen::MatrixXd>::computeInPlace();              \
  PREFIX template void Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>::computeInPlace();  \
  PREFIX template Eigen::JacobiSVD<Eigen::MatrixXd>& Eigen::JacobiSVD<Eigen::MatrixXd>::compute(   \
      const Eigen::MatrixXd&, unsigned int);                                                       \
  PREFIX template void Eigen::HessenbergDecomposition<Eigen::MatrixXd>::_compute(                  \
      Eigen::MatrixXd&, Eigen::HessenbergDecomposition<Eigen::MatrixXd>::CoeffVectorType&,         \
      Eigen::HessenbergDecomposition<Eigen::MatrixXd>::VectorType&);                               \
  PREFIX template Eigen::EigenSolver<Eigen::MatrixXd>&                                             \
  Eigen::EigenSolver<Eigen::MatrixXd>::compute<Eigen::MatrixXd>(                                   \
      const Eigen::EigenBase<Eigen::MatrixXd>&, bool);                                             \
  PREFIX template void Eigen::EigenSolver<Eigen::MatrixXd>::doComputeEigenvectors();               \
  RIGLOOP_EIGEN_GEMV(PREFIX, double, Eigen::ColMajor, Eigen::RowMajor, false);                     \
  RIGLOOP_EIGEN_GEMV(PREFIX, double, Eigen::ColMajor, Eigen::ColMajor, false);                     \
  RIGLOOP_EIGEN_GEMV(PREFIX, double, Eigen::RowMajor, Eigen::ColMajor, false);                     \
  RIGLOOP_EIGEN_GEMV(PREFIX, std::complex<double>, Eigen::ColMajor, Eigen::RowMajor, false);       \
  RIGLOOP_EIGEN_GEMV(PREFIX, std::complex<double>, Eigen::RowMajor, Eigen::ColMajor, false);       \
  RIGLOOP_EIGEN_GEMV(PREFIX, std::complex<double>, Eigen::RowMajor, Eigen::ColMajor, true);        \
  PREFIX template void Eigen::internal::make_block_householder_triangular_factor(                  \
      rigloop::core::eigen_instances::RowMajorXd&, const rigloop::core::eigen_instances::BlockXd&, \
      const rigloop::core::eigen_instances::CoeffsBlock&);                                         \
  PREFIX template void Eigen::internal::make_block_householder_triangular_factor(                  \
      rigloop::core::eigen_instances::RowMajorXd&, const rigloop::core::eigen_instances::BlockXd&, \
      const rigloop::core::eigen_instances::CoeffsSegment&);                                       \
  PREFIX template void Eigen::internal::apply_block_householder_on_the_left(                       \
      rigloop::core::eigen_instances::BlockXd&, const rigloop::core::eigen_instances::BlockXd&,    \
      const rigloop::core::eigen_instances::CoeffsSegment&, bool)

namespace rigloop::core::eigen_instances {
using RowMajorXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using BlockXd = Eigen::Block<Eigen::MatrixXd, Eigen::Dynamic, Eigen::Dynamic, false>;
using CoeffsBlock = Eigen::Block<const Eigen::VectorXd, Eigen::Dynamic, 1, false>;
using CoeffsSegment = Eigen::VectorBlock<const Eigen::VectorXd, Eigen::Dynamic>;
}  // namespace rigloop::core::eigen_instances

RIGLOOP_EIGEN_MEMBERS(extern);
