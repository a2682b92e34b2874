#pragma once
// SUNDIALS glue shared by the 1D pseudo-time march (pseudo_time.cpp) and the 2D one
// (newton2d_march.cpp): the one error check, and owners that free each SUNDIALS object on every
// path out of a march, a thrown exception included. Private to the solvers layer.
#include <cvode/cvode.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nvector.h>

#include <cstdlib>
#include <string>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo::sundials {

/// Every SUNDIALS call that returns a flag goes through this: a negative flag is an error.
inline void check(int flag, const char* call) {
  if (flag < 0) throw ExternalError(fmt::format("SUNDIALS {} failed with flag {}", call, flag));
}

/// CVODE's name of a return flag. CVodeGetReturnFlagName returns a malloc'd string that the
/// caller frees (the leak LeakSanitizer found on every failed march).
inline std::string cvode_flag_name(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string s = name ? name : "?";
  std::free(name);
  return s;
}

/// Owner of one SUNDIALS handle; `Free` is the library's destroy function for it. Declare the
/// owners of a march in creation order: they are then freed in reverse, the context last.
template <class T, void (*Free)(T)>
class Owner {
 public:
  Owner() = default;
  explicit Owner(T h) : h_(h) {}
  ~Owner() {
    if (h_) Free(h_);
  }
  Owner(const Owner&) = delete;
  Owner& operator=(const Owner&) = delete;
  /// Takes `h` (freeing what was held before).
  void reset(T h) {
    if (h_) Free(h_);
    h_ = h;
  }
  T get() const { return h_; }
  operator T() const { return h_; }  // so owners pass straight to SUNDIALS calls

 private:
  T h_ = nullptr;
};

namespace detail {
inline void free_context(SUNContext c) { SUNContext_Free(&c); }
inline void free_vector(N_Vector v) { N_VDestroy(v); }
inline void free_matrix(SUNMatrix A) { SUNMatDestroy(A); }
inline void free_linear_solver(SUNLinearSolver LS) { SUNLinSolFree(LS); }
inline void free_cvode(void* mem) { CVodeFree(&mem); }
}  // namespace detail

using Context = Owner<SUNContext, detail::free_context>;
using Vector = Owner<N_Vector, detail::free_vector>;
using Matrix = Owner<SUNMatrix, detail::free_matrix>;
using LinearSolver = Owner<SUNLinearSolver, detail::free_linear_solver>;
using CvodeMemory = Owner<void*, detail::free_cvode>;

/// A SUNDIALS context on `comm` (nullptr: no communicator, the serial case).
inline SUNContext make_context(void* comm) {
  SUNContext ctx = nullptr;
  check(SUNContext_Create(comm, &ctx), "SUNContext_Create");
  return ctx;
}

/// CVODE memory for BDF (the pseudo-time marches are stiff), checked.
inline void* make_cvode_bdf(SUNContext ctx) {
  void* mem = CVodeCreate(CV_BDF, ctx);
  if (!mem) throw ExternalError("CVodeCreate failed");
  return mem;
}

}  // namespace nlrheo::sundials
