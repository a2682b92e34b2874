#pragma once
/// The physical range of the scene numbers that need one, declared once, with why each bound is
/// what it is (the scene readers apply them after the sign rules: "must be > 0" stays first).
///
/// ParamReader already refuses, for every number, non-finite values (nan, inf) and subnormal
/// ones (|x| < 2.2e-308: no quantity of a scene is that small, and 1/x overflows; zero is
/// written 0). The bounds here add magnitudes no physical scene has: such a value is a typo or a
/// unit mistake, and would otherwise end in an overflow, an allocation failure, a solver that
/// gives up or a run that never ends, instead of a message naming the key. They are wide: every
/// committed scene and campaign sits two or more decades inside them.
/// Units as everywhere: d = rho = 1, stresses in the scene's pressure unit, time d sqrt(rho/P).
#include "nlrheo/core/param_reader.hpp"

namespace nlrheo {

namespace ranges {

/// Every length of a scene (cell H and Delta, slab L, incline h, annulus radii, chute W,
/// planar_gravity L, field2d L_x and L_z, the DEM's H, Delta and L_x). Granular scenes span
/// 1 to 1e4 grain diameters; at 1e6 d a grid or a box of grains is already beyond any machine,
/// and larger values overflow grid spacings and products such as L_x H.
inline constexpr Range kLength{0, 1e6, "grain diameters: no granular scene is larger than 1e6 d"};

/// The exponent of mu(I) - mu_c = b I^alpha. Measured exponents are 0.3 to 1.5 (the paper's:
/// 0.5 frictionless, 1.0 frictional; the calibration scans 0.05 to 5). Far outside, the local
/// inverse I_loc = ((mu - mu_c)/b)^(1/alpha) under- or overflows double precision and the
/// solver cannot start.
inline constexpr Range kAlpha{0.01, 10, "the exponent of mu(I): 0.3 to 1.5 in the literature"};

/// The non-local constant nu, when not 0 (the local rheology). Its length sqrt(nu) d is a
/// grain scale (the paper: nu = 7.8 and 8.1); tests approach the local limit down to 1e-3.
/// Below 1e-6 (a length of 1e-3 d) nothing is left of the non-local term but its stiffness,
/// which no solver resolves (nu = 1e-9 failed in 2D); above 1e6 its length exceeds every scene.
inline constexpr Range kNu{1e-6, 1e6, "non-local constant: 0 (local) or 1e-6 to 1e6; the paper's is ~8"};

/// Stresses and velocities that set the scale of a scene (pressures, wall velocities, weight
/// per volume) are O(1) in the scene's own units; 1e6 is a unit mistake, and keeps their
/// products (tau = Y mu_c P, k_n = k_n/P P_w) far from overflow.
inline constexpr Range kScale{0, 1e6, "in the scene's units these are O(1)"};

// ---- the DEM (dem/shear_cell.hpp) ------------------------------------------------------------

/// k_n/P: results are on the rigid plateau above 1e3 (the paper's 1e4); at 10 grains overlap by
/// a tenth of a diameter under P. Above 1e9 the time step t_c/n_c is below 1e-5 for nothing.
inline constexpr Range kStiffness{10, 1e9, "k_n/P: rigid above 1e3; below 10 grains overlap by 0.1 d"};

/// Steps per contact time: fewer than 10 is unstable or inaccurate (shear_cell.cpp); more than
/// 1e4 only costs (50 is converged).
inline constexpr Range kStepsPerContact{10, 1e4,
                                        "steps per contact time: 10 is the stability limit, 50 is converged"};

/// Grain friction: measured coefficients are 0 to 1; beyond 10 sliding never happens and the
/// results no longer move.
inline constexpr Range kGrainFriction{0, 10, "grain friction coefficients are 0 to 1"};

/// Tangential dashpot as a fraction of the normal one (LAMMPS's default 0.5; our campaigns go to 2).
inline constexpr Range kTangentialDamping{0, 10, "a fraction of the normal dashpot: LAMMPS's default is 0.5"};

/// Wall velocity in sqrt(P/rho): the dense regime ends near I ~ 1, U_w ~ L; faster walls also
/// move further than a grain's neighbour margin in one step.
inline constexpr Range kWallVelocity{-100, 100, "sqrt(P/rho): beyond |U_w| ~ L the flow is no longer dense"};

/// Buffer forcing over P_w: the buffers raise P by about 1.8 g (measured), so 10 P_w already
/// compresses the bulk to ~20 P_w, out of the rigid regime at the scene's k_n/P.
inline constexpr double kMaxBufferForcing = 10;

/// Times (transient, averaging window, sampling, checkpoints) in d sqrt(rho/P): the longest
/// runs of the literature average over 1e4; 1e6 keeps step counts t/dt far inside 64 bits.
inline constexpr Range kDuration{0, 1e6, "d sqrt(rho/P): the longest runs average over 1e4"};

/// Profile bins: narrower than 0.01 d, no grain centre falls in most bins of a sample, and the
/// bin count (H + 2 Delta)/bin grows without purpose.
inline constexpr Range kBin{0.01, 0.5, "grain diameters: 0.01 d to half a grain"};

}  // namespace ranges
}  // namespace nlrheo
