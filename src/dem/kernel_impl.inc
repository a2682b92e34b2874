// The W-lane pair and gather loops (see kernel.hpp). Included by kernel_<isa>.cpp after
// defining NLRHEO_KERNEL_W (lanes: 2, 4 or 8), NLRHEO_KERNEL_NS (a namespace of its own),
// NLRHEO_KERNEL_NAME (a string) and NLRHEO_KERNEL_SET (the KernelSet of kernel.hpp it defines).
//
// The contact laws themselves are policies in contact_laws.inc, included below: this file is
// the machinery they run in (loading and transposing grain records, storing force records, the
// pair loop over the list, the gather), written once for every law.
//
// Written with GCC vector extensions: `vd` is W doubles and + - * / and comparisons act
// lane by lane, so a contact law reads as the scalar one. Lane shuffles and sqrt use the
// instruction set's intrinsics where there is one. Nothing from the standard library is used:
// this file is compiled with -m flags the CPU may lack, and an inline library function emitted
// here could be the copy the linker keeps for the whole program.
#include "kernel.hpp"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#define NLRHEO_AI inline __attribute__((always_inline))

namespace nlrheo::dem::detail {
namespace NLRHEO_KERNEL_NS {
namespace {

constexpr int W = NLRHEO_KERNEL_W;
typedef double vd __attribute__((vector_size(8 * W)));
typedef long long vi __attribute__((vector_size(8 * W)));
typedef double vdu __attribute__((vector_size(8 * W), aligned(8)));  // unaligned access

NLRHEO_AI vd load(const double* p) { return *reinterpret_cast<const vdu*>(p); }
NLRHEO_AI void store(double* p, vd a) { *reinterpret_cast<vdu*>(p) = a; }
NLRHEO_AI vd splat(double a) {
  vd v;
  for (int l = 0; l < W; ++l) v[l] = a;
  return v;
}
// a > b ? a : b lane by lane: the scalar kernel's max (maxsd), not fmax.
NLRHEO_AI vd max_gt(vd a, vd b) { return a > b ? a : b; }
NLRHEO_AI vd abs(vd a) { return reinterpret_cast<vd>(reinterpret_cast<vi>(a) & 0x7fffffffffffffffLL); }
// copysign(a, s) for a >= +0.
NLRHEO_AI vd with_sign_of(vd a, vd s) {
  return reinterpret_cast<vd>(reinterpret_cast<vi>(a) |
                              (reinterpret_cast<vi>(s) & static_cast<long long>(0x8000000000000000ULL)));
}
NLRHEO_AI vd zero_unless(vi m, vd a) { return m ? a : splat(0.0); }

NLRHEO_AI vd sqrt(vd a) {
#if NLRHEO_KERNEL_W == 8 && defined(__AVX512F__)
  const __m512d m = reinterpret_cast<__m512d>(a);  // (mask form: GCC 12 warns about the plain one)
  return reinterpret_cast<vd>(_mm512_mask_sqrt_pd(m, 0xff, m));
#elif NLRHEO_KERNEL_W == 4 && defined(__AVX__)
  return reinterpret_cast<vd>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(a)));
#elif NLRHEO_KERNEL_W == 2 && defined(__SSE2__)
  return reinterpret_cast<vd>(_mm_sqrt_pd(reinterpret_cast<__m128d>(a)));
#else
  vd r;
  for (int l = 0; l < W; ++l) r[l] = __builtin_sqrt(a[l]);
  return r;
#endif
}

// Position, velocity, spin and radius of the W grains at byte offsets off[0..W-1] of g: the
// records are loaded whole and transposed (cheaper than one gather per field).
struct Grains {
  vd x, z, vx, vz, w, r;
};

NLRHEO_AI Grains load_grains(const Body* g, const std::int32_t* off) {
  const char* base = reinterpret_cast<const char*>(g);
  auto rec = [&](int l) { return reinterpret_cast<const double*>(base + off[l]); };
  Grains o;
#if NLRHEO_KERNEL_W == 2
  typedef double v2 __attribute__((vector_size(16)));
  const double *a = rec(0), *b = rec(1);
  const v2 a0 = *reinterpret_cast<const v2*>(a), b0 = *reinterpret_cast<const v2*>(b);
  const v2 a1 = *reinterpret_cast<const v2*>(a + 2), b1 = *reinterpret_cast<const v2*>(b + 2);
  const v2 a2 = *reinterpret_cast<const v2*>(a + 4), b2 = *reinterpret_cast<const v2*>(b + 4);
  const vi lo = {0, 2}, hi = {1, 3};
  o.x = __builtin_shuffle(a0, b0, lo);
  o.z = __builtin_shuffle(a0, b0, hi);
  o.vx = __builtin_shuffle(a1, b1, lo);
  o.vz = __builtin_shuffle(a1, b1, hi);
  o.w = __builtin_shuffle(a2, b2, lo);
  o.r = __builtin_shuffle(a2, b2, hi);
#elif NLRHEO_KERNEL_W == 4
  // Each record as two halves (x, z, vx, vz) and (w, r, 1/m, 1/I); a 4x4 transpose of the first
  // halves and half of one of the second.
  vd h0[4], h1[4];
  for (int l = 0; l < 4; ++l) {
    h0[l] = *reinterpret_cast<const vd*>(rec(l));
    h1[l] = *reinterpret_cast<const vd*>(rec(l) + 4);
  }
  const vi even = {0, 4, 2, 6}, odd = {1, 5, 3, 7}, low = {0, 1, 4, 5}, high = {2, 3, 6, 7};
  const vd t0 = __builtin_shuffle(h0[0], h0[1], even), t1 = __builtin_shuffle(h0[0], h0[1], odd);
  const vd t2 = __builtin_shuffle(h0[2], h0[3], even), t3 = __builtin_shuffle(h0[2], h0[3], odd);
  o.x = __builtin_shuffle(t0, t2, low);
  o.vx = __builtin_shuffle(t0, t2, high);
  o.z = __builtin_shuffle(t1, t3, low);
  o.vz = __builtin_shuffle(t1, t3, high);
  const vd u0 = __builtin_shuffle(h1[0], h1[1], even), u1 = __builtin_shuffle(h1[0], h1[1], odd);
  const vd u2 = __builtin_shuffle(h1[2], h1[3], even), u3 = __builtin_shuffle(h1[2], h1[3], odd);
  o.w = __builtin_shuffle(u0, u2, low);
  o.r = __builtin_shuffle(u1, u3, low);
#elif NLRHEO_KERNEL_W == 8
  // An 8x8 transpose of the records, skipping the outputs not needed (1/m, 1/I).
  vd R[8];
  for (int l = 0; l < 8; ++l) R[l] = *reinterpret_cast<const vd*>(rec(l));
  const vi even = {0, 8, 2, 10, 4, 12, 6, 14}, odd = {1, 9, 3, 11, 5, 13, 7, 15};
  const vi q_lo = {0, 1, 8, 9, 4, 5, 12, 13}, q_hi = {2, 3, 10, 11, 6, 7, 14, 15};
  const vi h_lo = {0, 1, 2, 3, 8, 9, 10, 11}, h_hi = {4, 5, 6, 7, 12, 13, 14, 15};
  vd L[4], H[4];  // L: (x, x, vx, vx, w, w, 1/m, 1/m) of grains 2q, 2q+1; H: (z, z, vz, vz, r, r, ..)
  for (int q = 0; q < 4; ++q) {
    L[q] = __builtin_shuffle(R[2 * q], R[2 * q + 1], even);
    H[q] = __builtin_shuffle(R[2 * q], R[2 * q + 1], odd);
  }
  vd XW[2], VX[2], ZR[2], VZ[2];  // grains 4h .. 4h+3: (x x x x w w w w), (vx.. 1/m..), (z.. r..), (vz..)
  for (int h = 0; h < 2; ++h) {
    XW[h] = __builtin_shuffle(L[2 * h], L[2 * h + 1], q_lo);
    VX[h] = __builtin_shuffle(L[2 * h], L[2 * h + 1], q_hi);
    ZR[h] = __builtin_shuffle(H[2 * h], H[2 * h + 1], q_lo);
    VZ[h] = __builtin_shuffle(H[2 * h], H[2 * h + 1], q_hi);
  }
  o.x = __builtin_shuffle(XW[0], XW[1], h_lo);
  o.w = __builtin_shuffle(XW[0], XW[1], h_hi);
  o.vx = __builtin_shuffle(VX[0], VX[1], h_lo);
  o.z = __builtin_shuffle(ZR[0], ZR[1], h_lo);
  o.r = __builtin_shuffle(ZR[0], ZR[1], h_hi);
  o.vz = __builtin_shuffle(VZ[0], VZ[1], h_lo);
#else
#error "NLRHEO_KERNEL_W must be 2, 4 or 8"
#endif
  return o;
}

#include "contact_laws.inc"

// Pair force records of W pairs at out[0..W-1]: (fx, fz, ft, 0, -fx, -fz, ft, 0) per pair,
// the lanes transposed into records with shuffles.
NLRHEO_AI void store_forces(PairForce* out, vd fx, vd fz, vd ft) {
  const vd zero = splat(0.0);
  vi flip;  // the sign bits of x and z in each 4-double half record
  for (int l = 0; l < W; ++l) flip[l] = (l % 4 < 2) ? static_cast<long long>(0x8000000000000000ULL) : 0;
  double* o = reinterpret_cast<double*>(out);
#if NLRHEO_KERNEL_W == 2
  typedef double v2 __attribute__((vector_size(16)));
  const vi lo = {0, 2}, hi = {1, 3};
  const v2 xz[2] = {__builtin_shuffle(fx, fz, lo), __builtin_shuffle(fx, fz, hi)};
  const v2 t0[2] = {__builtin_shuffle(ft, zero, lo), __builtin_shuffle(ft, zero, hi)};
  for (int l = 0; l < 2; ++l) {
    *reinterpret_cast<v2*>(o + 8 * l) = xz[l];
    *reinterpret_cast<v2*>(o + 8 * l + 2) = t0[l];
    *reinterpret_cast<v2*>(o + 8 * l + 4) = reinterpret_cast<v2>(reinterpret_cast<vi>(xz[l]) ^ flip);
    *reinterpret_cast<v2*>(o + 8 * l + 6) = t0[l];
  }
#elif NLRHEO_KERNEL_W == 4
  const vi a_lo = {0, 4, 1, 5}, a_hi = {2, 6, 3, 7}, r_lo = {0, 1, 4, 5}, r_hi = {2, 3, 6, 7};
  const vd a = __builtin_shuffle(fx, fz, a_lo), b = __builtin_shuffle(fx, fz, a_hi);
  const vd c = __builtin_shuffle(ft, zero, a_lo), d = __builtin_shuffle(ft, zero, a_hi);
  const vd rec[4] = {__builtin_shuffle(a, c, r_lo), __builtin_shuffle(a, c, r_hi),
                     __builtin_shuffle(b, d, r_lo), __builtin_shuffle(b, d, r_hi)};
  for (int l = 0; l < 4; ++l) {
    *reinterpret_cast<vd*>(o + 8 * l) = rec[l];
    *reinterpret_cast<vd*>(o + 8 * l + 4) = reinterpret_cast<vd>(reinterpret_cast<vi>(rec[l]) ^ flip);
  }
#elif NLRHEO_KERNEL_W == 8
  const vi a_lo = {0, 8, 1, 9, 2, 10, 3, 11}, a_hi = {4, 12, 5, 13, 6, 14, 7, 15};
  const vi p_lo = {0, 1, 8, 9, 2, 3, 10, 11}, p_hi = {4, 5, 12, 13, 6, 7, 14, 15};
  const vi r_lo = {0, 1, 2, 3, 8, 9, 10, 11}, r_hi = {4, 5, 6, 7, 12, 13, 14, 15};
  const vd a = __builtin_shuffle(fx, fz, a_lo), b = __builtin_shuffle(fx, fz, a_hi);
  const vd c = __builtin_shuffle(ft, zero, a_lo), d = __builtin_shuffle(ft, zero, a_hi);
  const vd pos[4] = {__builtin_shuffle(a, c, p_lo), __builtin_shuffle(a, c, p_hi),
                     __builtin_shuffle(b, d, p_lo), __builtin_shuffle(b, d, p_hi)};
  for (int h = 0; h < 4; ++h) {  // pos[h]: first halves of records 2h, 2h+1
    const vd neg = reinterpret_cast<vd>(reinterpret_cast<vi>(pos[h]) ^ flip);
    *reinterpret_cast<vd*>(o + 16 * h) = __builtin_shuffle(pos[h], neg, r_lo);
    *reinterpret_cast<vd*>(o + 16 * h + 8) = __builtin_shuffle(pos[h], neg, r_hi);
  }
#endif
}

NLRHEO_AI void store_force(PairForce& o, double fx, double fz, double ft) {
  o = PairForce{fx, fz, ft, 0.0, -fx, -fz, ft, 0.0};
}

// Pairs [k0, k1) with the contact law Law (contact_laws.inc): full chunks of W with vector
// loads and stores; the last, partial chunk repeats its last pair in the missing lanes and stores
// only the lanes that exist (the next pairs may belong to another thread).
template <class Law>
void pairs(const PairArgs& A, std::size_t k0, std::size_t k1) {
  constexpr bool spring = Law::kSpring;
  std::size_t k = k0;
  for (; k + W <= k1; k += W) {
    const PairOut o =
        Law::force(A, load_grains(A.g, A.i_off + k), load_grains(A.g, A.j_off + k), load(A.sx + k),
                   load(A.sz + k), load(A.damp + k), spring ? load(A.xi + k) : splat(0.0));
    store_forces(A.out + k, o.fx, o.fz, o.ft);
    if constexpr (spring) store(A.xi + k, o.xi);
  }
  if (k == k1) return;
  const int n = static_cast<int>(k1 - k);
  std::int32_t io[W], jo[W];
  vd sx, sz, damp, xi;
  for (int l = 0; l < W; ++l) {
    const std::size_t q = k + static_cast<std::size_t>(l < n ? l : n - 1);
    io[l] = A.i_off[q];
    jo[l] = A.j_off[q];
    sx[l] = A.sx[q];
    sz[l] = A.sz[q];
    damp[l] = A.damp[q];
    xi[l] = spring ? A.xi[q] : 0.0;
  }
  const PairOut o = Law::force(A, load_grains(A.g, io), load_grains(A.g, jo), sx, sz, damp, xi);
  for (int l = 0; l < n; ++l) {
    store_force(A.out[k + static_cast<std::size_t>(l)], o.fx[l], o.fz[l], o.ft[l]);
    if constexpr (spring) A.xi[k + static_cast<std::size_t>(l)] = o.xi[l];
  }
}

// The pair loop of every law in ContactLaws, at its ContactLaw's place.
template <class... Laws>
constexpr PairLoops pair_loops(LawList<Laws...>) {
  static_assert(sizeof...(Laws) == kContactLaws, "one policy per ContactLaw");
  PairLoops t{};
  ((t.at[static_cast<int>(Laws::kId)] = &pairs<Laws>), ...);
  return t;
}
constexpr PairLoops kPairLoops = pair_loops(ContactLaws{});
// Checked on the ids, not on the table's pointers: comparing a function's address with null is
// not a constant expression under -fsanitize=address (GCC 12).
template <class... Laws>
constexpr bool covers_every_law(LawList<Laws...>) {
  bool seen[kContactLaws] = {};
  ((seen[static_cast<int>(Laws::kId)] = true), ...);
  for (bool s : seen)
    if (!s) return false;
  return true;
}
static_assert(covers_every_law(ContactLaws{}), "every ContactLaw needs its policy in ContactLaws");

// The force sums of grain chunks [c0, c1) (kernel.hpp): each of the chunk's kChunk grains
// adds its records (fx, fz, ft, 0) row by row, a record per vector operation (two with SSE2).
void gather(const GatherArgs& G, std::size_t c0, std::size_t c1) {
  typedef double v4 __attribute__((vector_size(32)));
  const char* base = reinterpret_cast<const char*>(G.pf);
  for (std::size_t c = c0; c < c1; ++c) {
    const std::int32_t at = G.chunk_at[c];
    const int rows = (G.chunk_at[c + 1] - at) / kChunk;
    v4 acc[kChunk];
    for (int l = 0; l < kChunk; ++l) acc[l] = v4{0.0, 0.0, 0.0, 0.0};
    const std::int32_t* e = G.entry + at;
    for (int q = 0; q < rows; ++q, e += kChunk)
      for (int l = 0; l < kChunk; ++l) acc[l] = acc[l] + *reinterpret_cast<const v4*>(base + e[l]);
    v4* out = reinterpret_cast<v4*>(G.sum + c * kChunk);
    for (int l = 0; l < kChunk; ++l) out[l] = acc[l];
  }
}

}  // namespace
}  // namespace NLRHEO_KERNEL_NS

// Declared in kernel.hpp (so of external linkage), constant-initialised.
const KernelSet NLRHEO_KERNEL_SET = {NLRHEO_KERNEL_NAME, NLRHEO_KERNEL_W, NLRHEO_KERNEL_NS::kPairLoops,
                                     NLRHEO_KERNEL_NS::gather};

}  // namespace nlrheo::dem::detail
