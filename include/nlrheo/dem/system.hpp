#pragma once
/// The 2D DEM kernel: disks with linear spring–dashpot contacts, Coulomb friction with
/// tangential history, rotation, rigid rough walls and the paper's buffer forcing.
///
/// Units: grain diameter d = 1, 2D density rho = 1 (mass of a disk m = rho pi r^2, moment of
/// inertia m r^2 / 2), pressure P = 1 (force per length); time d sqrt(rho/P).
///
/// Contact law for two disks i, j with radii r_i, r_j at distance r < r_i + r_j
/// (overlap delta = r_i + r_j - r, normal n = (x_i - x_j)/r, tangent t = (-n_z, n_x)):
///   F_n = k_n delta - c_ij v_n,            v_n = (v_i - v_j).n
///   c_ij = 2 zeta sqrt(m_ij k_n),          zeta = -ln e / sqrt(pi^2 + ln^2 e)
///   m_ij = m_i m_j/(m_i + m_j), or m_i when j is a wall grain (walls have infinite mass)
/// so that every pair has restitution e and contact time t_c = pi / (omega_0 sqrt(1 - zeta^2)),
/// omega_0 = sqrt(k_n / m_ij). The force is not clipped at zero: the closed form above is then
/// exact (the small attraction at the end of a contact is the price; LAMMPS gran/hooke does the
/// same). Friction (Cundall–Strack): the tangential spring xi integrates the sliding velocity
///   v_t = (v_i - v_j).t - (r_i w_i + r_j w_j),   xi += v_t dt,   F_t = -k_t xi,
/// capped at |F_t| <= mu_p max(F_n, 0), with xi rescaled to -F_t/k_t while sliding.
/// Optional tangential dashpot (damp_t > 0): F_t = -k_t xi - c_t v_t with c_t = damp_t c_ij,
/// capped as above, and xi rescaled to -(F_t + c_t v_t)/k_t while sliding (LAMMPS
/// gran/hooke/history with gamma_t = damp_t gamma_n; its default is damp_t = 1/2).
/// Force on i: F_n n + F_t t; on j the opposite; torque -r_i F_t on i and -r_j F_t on j.
///
/// Integration: velocity Verlet (kick dt/2, drift dt, forces, kick dt/2) with the half-step
/// velocities in the dashpot and in the tangential increment (as LAMMPS). dt = t_c,min / n_c,
/// t_c,min from the stiffest pair (smallest m_ij: two of the lightest free grains).
///
/// Walls (optional): two rigid clusters of glued grains (no wall–wall contacts, no rotation).
/// Their x-motion is prescribed (velocity ±U_w) or driven by a prescribed shear stress tau
/// (M dV_x/dt = F_x,contacts ± tau L_x); the top wall's z obeys
/// M dV_z/dt = F_z,contacts - P_w L_x. M is the sum of a wall's grain masses.
///
/// Buffer forcing (optional): f_z = m g [ -exp(-(z - z_c)^2/2) + exp(-(z + z_c)^2/2) ],
/// z_c = (H + Delta)/2, skipped where both Gaussians are below 3e-18 (|z -+ z_c| > 9 d).
///
/// Only what the configuration asks for is computed: the step loop is a template on
/// friction / forcing / wall mode / external loads, chosen once when stepping starts.
///
/// Determinism: forces are first written per pair, then gathered per grain in an order fixed by
/// the neighbour list, so results are bit-identical for any number of threads, and a run
/// restored from a checkpoint (State) continues bit for bit.
///
/// Layout: the kernel steps its own copy of the grains, free grains sorted by neighbour-list cell
/// at every list rebuild (an order that depends only on the positions at that rebuild, which
/// State keeps in x_ref, z_ref); State stays in the caller's order and is brought up to date at
/// the end of advance().
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace nlrheo::dem {

/// Grain kinds, numbered as LAMMPS atom types in data files.
enum class GrainType : int { kFree = 1, kBottomWall = 2, kTopWall = 3 };

enum class WallMode : int {
  kNone = 0,      ///< no walls: periodic in x and z (tests of conservation laws)
  kVelocity = 1,  ///< walls at prescribed x-velocity: bottom -U_w, top +U_w
  kStress = 2,    ///< walls driven by shear stress: top +tau L_x, bottom -tau L_x
  kFixed = 3,     ///< walls held still (the incline's base, dem/incline.hpp): they never move
};

/// Contact and integration parameters, as the paper's symbols.
struct ContactParams {
  double kn = 1e4;    ///< normal stiffness k_n [P]; k_t = 0.5 k_n
  double e = 0.9;     ///< normal restitution, in (0, 1]
  double mu_p = 0.4;  ///< interparticle friction; 0 = frictionless (no tangential history)
  double n_c = 50;    ///< time steps per (shortest) contact time, >= 10
  double damp_t = 0;  ///< tangential dashpot c_t / c_ij, >= 0 (friction only); 0 = none
};

/// Wall control and forcing.
struct Drive {
  WallMode mode = WallMode::kNone;
  double U_w = 0;  ///< wall speed [sqrt(P/rho)] (kVelocity)
  double tau = 0;  ///< applied shear stress [P] (kStress)
  double P_w = 1;  ///< normal load on the top wall [P] (kVelocity, kStress)
  /// false: the bottom wall is fixed in z and the top wall alone carries P_w. true: both walls
  /// carry P_w and move oppositely in z, so the cell stays centred on z = 0, where the buffer
  /// forcing is centred: the two buffers keep equal distances to their walls however much the
  /// packing dilates or compacts.
  bool both_walls_normal = false;
  double g = 0;    ///< buffer forcing amplitude [P/(rho d)]; 0 = no forcing term
  double z_c = 0;  ///< buffer centres at +-z_c [d]
};

/// Everything that defines the dynamical state: enough to continue a run bit for bit.
/// Structure of arrays; free grains first, then bottom-wall, then top-wall grains.
struct State {
  double Lx = 0;                        ///< period in x [d]
  double Lz = 0;                        ///< period in z (WallMode::kNone only) [d]
  std::vector<double> x, z, vx, vz, w;  ///< positions, velocities, angular velocities
  std::vector<double> fx, fz, tq;       ///< forces and torques at the current positions
  std::vector<double> r;                ///< radii [d]
  std::vector<GrainType> type;
  std::size_t n_free = 0, n_bottom = 0, n_top = 0;
  // Walls: velocity (x, z) and total contact force of each wall, and its z offset.
  double bottom_vx = 0, top_vx = 0, top_vz = 0, top_dz = 0;
  // Neighbour list reference (positions at the last build) and tangential history of contacts.
  std::vector<double> x_ref, z_ref;
  struct History {
    std::int32_t i, j;
    double xi;
  };
  std::vector<History> history;  ///< pairs (i < j) with a non-zero tangential spring
  std::uint64_t step = 0;
  bool forces_valid = false;  ///< fx, fz, tq correspond to the positions
  /// Running sums over steps of the contact force on the walls (walls only): top F_z always,
  /// top and bottom F_x with stress-controlled walls. Callers may reset them (not used by the
  /// dynamics), e.g. at the start of an averaging window.
  double sum_top_fz = 0, sum_top_fx = 0, sum_bottom_fx = 0;
  std::uint64_t sum_steps = 0;

  std::size_t size() const { return x.size(); }
};

/// Closed-form two-body results of the contact law (used for dt and by tests).
double damping_ratio(double e);                          ///< zeta(e)
double contact_time(double kn, double e, double m_eff);  ///< t_c = pi/(omega_0 sqrt(1 - zeta^2))
inline double disk_mass(double r) { return 3.14159265358979323846 * r * r; }

/// The instruction sets the pair and forcing loops can use on this CPU, widest first (of
/// "avx512", "avx2", and "sse2" or "generic"). Every one gives bit-identical results (the same
/// IEEE operations in the same order, no fused multiply-add), so the choice is only speed.
std::vector<std::string> kernel_isas();
/// The one in use: the widest, unless select_kernel_isa chose another.
std::string kernel_isa();
/// Selects one of kernel_isas() for the whole process (tests and benchmarks); false if the CPU
/// cannot run it. Takes effect at the next System::advance().
bool select_kernel_isa(const std::string& name);

/// Owns a State and advances it. Not copyable (it owns threads).
class System {
 public:
  /// `threads` >= 1 worker threads (the caller's thread is one of them). Throws InputError
  /// (nlrheo/core/error.hpp) if a period (L_x; L_z without walls) is below 2 (2 r_max + 0.2 d)
  /// (r_max over free grains), where the neighbour list's single periodic image per pair could
  /// miss a contact; if damp_t is negative or not finite; or if there are too many grains for
  /// the pair loop's 32-bit offsets.
  System(State state, ContactParams contact, Drive drive, int threads = 1);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  /// Time step dt = t_c,min / n_c.
  double dt() const { return dt_; }
  /// Shortest contact time (stiffest pair).
  double t_c_min() const { return t_c_min_; }

  /// Advances n steps. Never throws from inside the loop; `stop` (if given) is polled once per
  /// step and ends the call early when it becomes non-zero. Returns the number of steps done.
  std::uint64_t advance(std::uint64_t n, const volatile int* stop = nullptr);

  /// Constant external force and torque per grain (tests: loads on a single grain; the
  /// incline's gravity). Adds the term to the step only when set; empty vectors remove it.
  /// recompute_forces = false keeps the stored forces (a state restored from a checkpoint,
  /// whose forces already hold the load, or a load changed between two steps): the new load
  /// enters from the end of the next step, and the trajectory does not depend on where the
  /// stepping was cut into advance() calls.
  void set_external_load(std::vector<double> fx, std::vector<double> fz, std::vector<double> tq,
                         bool recompute_forces = true);

  const State& state() const { return state_; }
  State& mutable_state() { return state_; }  ///< caller must call invalidate_forces() after edits
  void invalidate_forces();

  /// Per-pair data of the current neighbour list (after advance(); for measurements).
  struct PairView {
    const std::int32_t* i;
    const std::int32_t* j;
    const double* sx;
    const double* sz;
    const double* fx;
    const double* fz;  ///< force on i from j (zero when not touching)
    std::size_t n;
  };
  PairView pairs() const;

  /// Sums of contact forces on the walls, from the per-pair forces (x and z of bottom, top).
  struct WallForces {
    double bottom_fx, bottom_fz, top_fx, top_fz;
  };
  WallForces wall_forces() const;

  /// Total kinetic energy (translation + rotation) of free grains and elastic energy of contacts
  /// (normal springs, and tangential springs when mu_p > 0; with mu_p = 0 there are none).
  double kinetic_energy() const;
  double elastic_energy() const;

  ContactParams contact() const { return contact_; }
  const Drive& drive() const { return drive_; }
  int threads() const;

  /// Where each thread's stepping time went, summed over advance() calls since construction
  /// [s]: the pair phase (pair forces, forcing terms), the end phase (force sums, kicks, drift;
  /// thread 0 also moves the walls), list rebuilds, and the whole loop. total minus the three
  /// parts is time spent waiting for the other threads at the two meeting points of a step.
  struct PhaseTimes {
    double pairs = 0, end = 0, rebuild = 0, total = 0;
  };
  std::vector<PhaseTimes> phase_times() const;

  struct Impl;  ///< opaque (neighbour list, threads, scratch)

 private:
  std::unique_ptr<Impl> impl_;
  State& state_;
  ContactParams contact_;
  Drive drive_;
  double dt_ = 0, t_c_min_ = 0;
};

}  // namespace nlrheo::dem
