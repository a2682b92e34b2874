#pragma once
/// The two materials of the paper (Bouzid et al., PRL 111, 238301, 2013; docs/physics.md):
/// its fitted mu(I) = mu_c + b I^alpha and non-local constant nu for frictionless (mu_p = 0) and
/// frictional (mu_p = 0.4) discs. One definition for the library (the DEM's default mu_c) and the
/// tests, which build their scenes from it.
namespace nlrheo {

struct PaperMaterial {
  const char* name;  ///< "frictional" or "frictionless"
  double mu_p;       ///< grain friction of the paper's DEM
  double mu_c, b, alpha, nu;
};

inline constexpr PaperMaterial kPaperFrictional{"frictional", 0.4, 0.267, 1.148, 1.0, 8.08};
inline constexpr PaperMaterial kPaperFrictionless{"frictionless", 0.0, 0.094, 0.518, 0.5, 7.83};
inline constexpr PaperMaterial kPaperMaterials[] = {kPaperFrictionless, kPaperFrictional};

}  // namespace nlrheo
