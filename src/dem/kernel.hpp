#pragma once
// The DEM's inner loops that run on several pairs (or grains) per instruction: the contact law
// of every listed pair, and the sums of pair forces on every free grain.
//
// One source (kernel_impl.inc) is compiled once per instruction set, W lanes wide: SSE2 (W = 2,
// the x86-64 baseline, or plain C++ elsewhere), AVX2 (W = 4) and AVX-512F (W = 8), each in a
// translation unit of its own with its own -m flags, and the widest one the CPU supports is
// chosen once per process at run time (the build never assumes more than the baseline).
//
// Every lane performs exactly the operations of the scalar contact law, in the same order, with
// IEEE-exact add, multiply, divide and sqrt and no fused multiply-add (the library is compiled
// with -ffp-contract=off, and neither -mavx2 nor -mavx512f enables FMA), so all widths give
// bit-identical results: which path a machine takes changes the speed, never a trajectory, and
// a run resumed on a machine with another instruction set continues bit for bit.
#include <cstddef>
#include <cstdint>

namespace nlrheo::dem::detail {

// One cache line per grain: what the pair loop reads of i and j, and what the kicks need.
struct alignas(64) Body {
  double x, z, vx, vz, w, r, inv_m, inv_I;
};

// What the pair loop writes per pair: the force on i from j with F_t, and the same as felt by
// j (force negated, exactly), so that summing a grain's forces is only additions of records.
struct alignas(64) PairForce {
  double fx, fz, ft, pad0, nfx, nfz, nft, pad1;
};
// The sums of pair forces on a grain, and of their F_t.
struct alignas(32) ForceSum {
  double fx, fz, ft, pad;
};

// The pair loop's inputs and outputs, per pair k in list order (inputs as structure of arrays,
// so that W consecutive pairs are one vector load). Pairs that do not touch get zero force (and
// zero spring).
struct PairArgs {
  const Body* g;
  const std::int32_t* i_off;  // byte offsets of grains i and j into g
  const std::int32_t* j_off;
  const double* sx;  // periodic shift added to x_i - x_j (and z)
  const double* sz;
  const double* damp;  // dashpot coefficient c_ij
  double* xi;          // tangential spring (friction only)
  PairForce* out;
  double kn, kt, mu, dt;
  double ct_ratio;  // tangential dashpot c_t / c_ij (ContactLaw::kFrictionDamped only)
};

// The contact force and F_t sums of every free grain, from the pair forces: grains in chunks
// of kChunk (internal order, from 0), a chunk's terms as a table [row][lane] of byte offsets
// into the PairForce records (the first half where the grain is the pair's first grain, then
// the second half where it is its second grain, each in pair order), padded to the chunk's
// longest list with a record that is always zero. Adding those zeros changes nothing (a sum
// that starts at +0 never becomes -0), so the sums are those of the plain loop, bit for bit.
// The rows loop is per chunk, so its exit is not mispredicted once per grain.
constexpr int kChunk = 8;
struct GatherArgs {
  const PairForce* pf;           // the pair forces, one zero record past the end
  const std::int32_t* entry;     // byte offset into pf of each table cell
  const std::int32_t* chunk_at;  // first table cell of each chunk; chunk c has
                                 // (chunk_at[c+1] - chunk_at[c]) / kChunk rows
  ForceSum* sum;                 // per grain
};

// The contact laws the pair loop can run. Each is a policy (contact_laws.inc) that the one
// W-lane pair loop of kernel_impl.inc is instantiated with, for every instruction set; a new
// contact effect is a new policy and its entry here.
enum class ContactLaw : int {
  kFrictionless = 0,  // normal spring-dashpot only (mu_p = 0): no tangential spring at all
  kFriction,          // Coulomb friction with a tangential spring
  kFrictionDamped,    // the same with the tangential dashpot (ContactParams::damp_t > 0)
};
constexpr int kContactLaws = 3;

// The law a scene needs: only what it asks for is simulated.
inline ContactLaw contact_law(double mu_p, double damp_t) {
  if (mu_p == 0) return ContactLaw::kFrictionless;
  return damp_t > 0 ? ContactLaw::kFrictionDamped : ContactLaw::kFriction;
}

// Pairs [k0, k1) of the list.
using PairLoop = void (*)(const PairArgs&, std::size_t k0, std::size_t k1);
// One pair loop per contact law, indexed by ContactLaw.
struct PairLoops {
  PairLoop at[kContactLaws];
};

struct KernelSet {
  const char* name;  // "avx512", "avx2", "sse2" or "generic"
  int width;         // lanes
  PairLoops pairs;
  // Chunks [c0, c1).
  void (*gather)(const GatherArgs&, std::size_t c0, std::size_t c1);

  PairLoop pair_loop(ContactLaw law) const { return pairs.at[static_cast<int>(law)]; }
};

// The kernel sets this build has, widest first; `supported` tells whether the CPU runs them.
struct KernelChoice {
  const KernelSet* set;
  bool supported;
};
const KernelChoice* kernel_sets(std::size_t& count);

// The set in use: the widest supported one, unless another was selected.
const KernelSet& active_kernels();

// Per ISA translation units.
extern const KernelSet kBaselineKernels;
#if defined(__x86_64__)
extern const KernelSet kAvx2Kernels;
extern const KernelSet kAvx512Kernels;
#endif

}  // namespace nlrheo::dem::detail
