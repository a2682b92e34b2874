#pragma once
// Owners of PETSc objects: each handle destroys its object when it goes out of scope, so a
// throwing NLRHEO_PETSC check (or a callback's exception rethrown) leaks nothing. Private to
// the solvers layer, like petsc_support.hpp.
#include <petscdm.h>
#include <petscksp.h>
#include <petscsnes.h>
#include <petscvec.h>

#include <utility>

namespace nlrheo::petsc {

// One destroy function per PETSc type (VecScatter is PetscSF in the PETSc versions we build with).
inline PetscErrorCode destroy(Vec* v) { return VecDestroy(v); }
inline PetscErrorCode destroy(Mat* m) { return MatDestroy(m); }
inline PetscErrorCode destroy(KSP* k) { return KSPDestroy(k); }
inline PetscErrorCode destroy(SNES* s) { return SNESDestroy(s); }
inline PetscErrorCode destroy(DM* d) { return DMDestroy(d); }
inline PetscErrorCode destroy(VecScatter* s) { return VecScatterDestroy(s); }
inline PetscErrorCode destroy(MatNullSpace* n) { return MatNullSpaceDestroy(n); }

/// Owner of one PETSc object. Creation functions write through `out()`; the handle converts to
/// the raw object for every other call. A destructor cannot report an error: the code PETSc
/// returns while destroying is dropped (the object is gone either way).
template <class T>
class Handle {
 public:
  Handle() = default;
  ~Handle() { release(); }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) release(), h_ = std::exchange(o.h_, nullptr);
    return *this;
  }

  /// Where a PETSc creation call stores the new object (whatever was held is destroyed first).
  T* out() {
    release();
    return &h_;
  }
  T get() const { return h_; }
  operator T() const { return h_; }
  explicit operator bool() const { return h_ != nullptr; }

 private:
  void release() {
    if (h_) (void)destroy(&h_);
    h_ = nullptr;
  }
  T h_ = nullptr;
};

}  // namespace nlrheo::petsc
