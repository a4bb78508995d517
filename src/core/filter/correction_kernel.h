// The two builds of the EKF correction kernels (correction_kernel.cpp): kernels_generic in the core,
// kernels_avx2 in libmono_msckf_kernels_avx2.so when that is built (MONO_MSCKF_HAVE_AVX2_KERNELS).
// Internal to the core; filter/update.h has the public kalmanCorrection, which dispatches.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/filter/update.h"

#ifndef MONO_MSCKF_KERNEL_NS
#define MONO_MSCKF_KERNEL_NS kernels_generic
#endif
#if defined(MONO_MSCKF_KERNEL_EXPORT)  // the AVX2 library: only these two functions leave it
#define MONO_MSCKF_KERNEL_API __attribute__((visibility("default")))
#else
#define MONO_MSCKF_KERNEL_API
#endif

namespace mono_msckf {

// Both namespaces hold the same two functions (see filter/update.h for what they do):
//   blockSparseCorrection: the EKF correction from the systems' block rows (dx, P in place);
//   kalmanCorrection: the same for one dense system H = [0 T 0] starting at column c0.
namespace kernels_generic {
bool blockSparseCorrection(const std::vector<const ProjectedFeature*>& features, int rows, double sigma2,
                           Eigen::MatrixXd* P, Eigen::VectorXd* dx);
bool kalmanCorrection(const Eigen::MatrixXd& T, const Eigen::VectorXd& r, int c0, double sigma2, Eigen::MatrixXd* P,
                      Eigen::VectorXd* dx, bool upper_triangular);
}  // namespace kernels_generic
namespace kernels_avx2 {
MONO_MSCKF_KERNEL_API bool blockSparseCorrection(const std::vector<const ProjectedFeature*>& features, int rows,
                                                 double sigma2, Eigen::MatrixXd* P, Eigen::VectorXd* dx);
MONO_MSCKF_KERNEL_API bool kalmanCorrection(const Eigen::MatrixXd& T, const Eigen::VectorXd& r, int c0, double sigma2,
                                            Eigen::MatrixXd* P, Eigen::VectorXd* dx, bool upper_triangular);
}  // namespace kernels_avx2

}  // namespace mono_msckf
