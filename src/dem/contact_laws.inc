// The contact laws of system.hpp as policies of the W-lane pair loop (kernel_impl.inc, which
// includes this file inside each instruction set's namespace, after its lane helpers and
// load_grains). A policy is a struct with
//   kId      its ContactLaw (kernel.hpp), where the pair loop instantiated with it is listed;
//   kSpring  whether it reads and writes the tangential spring xi of each pair;
//   force()  the force on i (fx, fz), F_t and the new spring of W pairs from the two grains'
//            records, the periodic shift, the dashpot c_ij and the old spring.
// Every lane performs the scalar law's operations in the scalar order, so all widths give the
// same bits; lanes that do not touch give zeros (no branch per pair). To add a contact effect,
// write its policy here, add its ContactLaw, and list it in ContactLaws below.

// What a law gives one lane: force on i (fx, fz), F_t, and the new spring.
struct PairOut {
  vd fx, fz, ft, xi;
};

// What every law shares: touching or not, the unit normal, the relative velocity and the
// normal force F_n = k_n delta - c_ij v_n.
struct NormalContact {
  vi touch;
  vd nx, nz, dvx, dvz, Fn;
};

NLRHEO_AI NormalContact normal_contact(const PairArgs& A, const Grains& a, const Grains& b, vd sx, vd sz,
                                       vd damp) {
  const vd dx = (a.x - b.x) + sx, dz = (a.z - b.z) + sz;
  const vd rs = a.r + b.r;
  const vd d2 = dx * dx + dz * dz;
  NormalContact c;
  c.touch = d2 < rs * rs;
  const vd dist = sqrt(max_gt(d2, splat(1e-300)));
  const vd inv = 1.0 / dist;
  c.nx = dx * inv;
  c.nz = dz * inv;
  c.dvx = a.vx - b.vx;
  c.dvz = a.vz - b.vz;
  const vd vn = c.dvx * c.nx + c.dvz * c.nz;
  c.Fn = A.kn * (rs - dist) - damp * vn;
  return c;
}

// mu_p = 0: the normal force alone, and no spring.
struct Frictionless {
  static constexpr ContactLaw kId = ContactLaw::kFrictionless;
  static constexpr bool kSpring = false;
  static NLRHEO_AI PairOut force(const PairArgs& A, const Grains& a, const Grains& b, vd sx, vd sz, vd damp,
                                 vd /*xi*/) {
    const NormalContact c = normal_contact(A, a, b, sx, sz, damp);
    PairOut o;
    o.fx = zero_unless(c.touch, c.Fn * c.nx);
    o.fz = zero_unless(c.touch, c.Fn * c.nz);
    o.ft = splat(0.0);
    o.xi = splat(0.0);
    return o;
  }
};

// Cundall–Strack friction: the spring integrates v_t, F_t = -k_t xi is capped at mu_p max(F_n, 0)
// and the spring rescaled while sliding. DampedT adds the tangential dashpot -c_t v_t,
// c_t = ct_ratio c_ij, to the trial force; a sliding contact then keeps the spring that gives
// the capped force with it (as LAMMPS).
template <bool DampedT>
struct CoulombFriction {
  static constexpr ContactLaw kId = DampedT ? ContactLaw::kFrictionDamped : ContactLaw::kFriction;
  static constexpr bool kSpring = true;
  static NLRHEO_AI PairOut force(const PairArgs& A, const Grains& a, const Grains& b, vd sx, vd sz, vd damp,
                                 vd xi) {
    const NormalContact c = normal_contact(A, a, b, sx, sz, damp);
    const vd vt = (c.dvz * c.nx - c.dvx * c.nz) - (a.r * a.w + b.r * b.w);
    const vd s0 = xi + vt * A.dt;
    vd Ft0 = -A.kt * s0, dash = splat(0.0);
    if constexpr (DampedT) {
      dash = (damp * A.ct_ratio) * vt;
      Ft0 = Ft0 - dash;
    }
    const vd cap = A.mu * max_gt(c.Fn, splat(0.0));
    const vi slide = abs(Ft0) > cap;
    const vd Ft = slide ? with_sign_of(cap, Ft0) : Ft0;
    vd xi1;
    if constexpr (DampedT) xi1 = slide ? -(Ft + dash) * (1.0 / A.kt) : s0;
    else xi1 = slide ? -Ft * (1.0 / A.kt) : s0;
    PairOut o;
    o.fx = zero_unless(c.touch, c.Fn * c.nx - Ft * c.nz);
    o.fz = zero_unless(c.touch, c.Fn * c.nz + Ft * c.nx);
    o.ft = zero_unless(c.touch, Ft);
    o.xi = zero_unless(c.touch, xi1);
    return o;
  }
};
using Friction = CoulombFriction<false>;
using FrictionDamped = CoulombFriction<true>;

// Every law, each compiled into every instruction set's pair loops (kernel_impl.inc).
template <class... Laws>
struct LawList {};
using ContactLaws = LawList<Frictionless, Friction, FrictionDamped>;
