// Stepping (system.hpp): the initial forces of a state, and the loop that advances it, run by
// the thread team with two meeting points per step. The per-grain and per-pair pieces it calls
// are in step_kernel.hpp, the list rebuilds in neighbour_list.cpp.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <type_traits>

#include "kernel.hpp"
#include "step_kernel.hpp"
#include "system_impl.hpp"

namespace nlrheo::dem {

namespace {
using namespace detail::step;
using detail::Body;
using detail::kSkin;
using detail::Vec2;
}  // namespace

namespace {

struct Stepper {
  System::Impl* I;
  State* s;
  ContactParams c;
  Drive d;
  double dt;

  StepView view() {
    StepView K{};
    K.g = I->g.data();
    K.f = I->f.data();
    K.tq = I->tq.data();
    K.mass = I->mass.data();
    K.ref = I->ref.data();
    K.pair_start = I->pair_start.data();
    K.inc_off = I->inc_off.data();
    K.inc = I->inc.data();
    K.bf = I->bf.data();
    K.efx = I->efx.data();
    K.efz = I->efz.data();
    K.etq = I->etq.data();
    K.nf = I->nf;
    K.isa = &detail::active_kernels();
    K.pa = {I->g.data(),  I->pi_off.data(), I->pj_off.data(),
            I->sx.data(), I->sz.data(),     I->damp.data(),
            I->xi.data(), I->pf.data(),     c.kn,
            I->kt,        c.mu_p,           dt,
            c.damp_t};
    K.pairs = K.isa->pair_loop(detail::contact_law(c.mu_p, c.damp_t));
    K.grav = d.g;
    K.z_c = d.z_c;
    K.ga = {I->pf.data(), I->entry.data(), I->chunk_at.data(), I->sums.data()};
    return K;
  }

  // Wraps positions into the box, re-sorts the grains and rebuilds the neighbour list, the
  // pair search shared by the team (rare: every few hundred steps). Called by all threads.
  void rebuild_now(int tid) {
    auto& team = I->team;
    const bool pz = d.mode == WallMode::kNone;
    // The springs to carry over are read from the old list by thread 1 while thread 0 sorts.
    if (tid == (team.size() > 1 ? 1 : 0)) {
      I->carried.clear();
      if (c.mu_p > 0) I->carried = I->current_history();
      I->index_history(I->carried);
    }
    if (tid == 0) {
      I->wrap(pz);
      I->rebuild_sort(false, pz, team.size());
    }
    team.barrier(tid);
    I->rebuild_pairs(tid);
    team.barrier(tid);
    I->rebuild_finish(tid, false, [&] { team.barrier(tid); });
    team.barrier(tid);
  }

  // Wall kick by half a step from the current wall forces (serial).
  template <WallMode M>
  void wall_kick(bool end_of_step) {
    if constexpr (M == WallMode::kNone || M == WallMode::kFixed) return;
    else {
      const double hdt = 0.5 * dt;
      const std::size_t n = I->n, nf = I->nf, nb = I->nb;
      const Vec2* f = I->f.data();
      double top_fz = 0;
      for (std::size_t p = nf + nb; p < n; ++p) top_fz += f[p].z;
      if (d.both_walls_normal) {
        // The walls move as z_top = -z_bottom: one degree of freedom, the half gap, driven by
        // the difference of the grains' pushes and the two loads P_w L_x.
        double bottom_fz = 0;
        for (std::size_t p = nf; p < nf + nb; ++p) bottom_fz += f[p].z;
        s->top_vz += (top_fz - bottom_fz - 2.0 * d.P_w * s->Lx) / (I->M_top + I->M_bottom) * hdt;
      } else {
        s->top_vz += (top_fz - d.P_w * s->Lx) / I->M_top * hdt;
      }
      if (end_of_step) {
        s->sum_top_fz += top_fz;
        ++s->sum_steps;
      }
      if constexpr (M == WallMode::kStress) {
        double bfx = 0, tfx = 0;
        for (std::size_t p = nf; p < nf + nb; ++p) bfx += f[p].x;
        for (std::size_t p = nf + nb; p < n; ++p) tfx += f[p].x;
        s->bottom_vx += (bfx - d.tau * s->Lx) / I->M_bottom * hdt;
        s->top_vx += (tfx + d.tau * s->Lx) / I->M_top * hdt;
        if (end_of_step) {
          s->sum_top_fx += tfx;
          s->sum_bottom_fx += bfx;
        }
      }
    }
  }

  // Walls: first half kick and drift (thread 0); returns their largest squared displacement.
  template <WallMode M>
  double walls_start(const StepView& K) {
    // Fixed walls keep their (zero) velocities and positions: nothing moves.
    if constexpr (M == WallMode::kNone || M == WallMode::kFixed) return 0.0;
    else {
      const std::size_t n = I->n, nf = I->nf;
      wall_kick<M>(false);
      s->top_dz += s->top_vz * dt;
      const double bvx = s->bottom_vx, tvx = s->top_vx, tvz = s->top_vz;
      const double bvz = d.both_walls_normal ? -tvz : 0.0;
      const std::size_t top0 = nf + I->nb;
      double md = 0;
      for (std::size_t p = nf; p < n; ++p) {
        Body& b = K.g[p];
        const bool top = p >= top0;
        b.vx = top ? tvx : bvx;
        b.vz = top ? tvz : bvz;
        b.x += b.vx * dt;
        b.z += b.vz * dt;
        const double ex = b.x - K.ref[p].x, ez = b.z - K.ref[p].z;
        md = std::max(md, ex * ex + ez * ez);
      }
      return md;
    }
  }

  template <bool Friction, bool Forcing, bool External, WallMode M>
  std::uint64_t run(std::uint64_t nsteps, const volatile int* stop) {
    auto& team = I->team;
    const int nt = team.size();
    const std::size_t n = I->n;
    const std::size_t nf = I->nf;
    const double half_skin2 = 0.25 * kSkin * kSkin;
    std::uint64_t done = 0;
    if (nsteps == 0) return 0;

    // Two meeting points per step: after the drift (all positions known) and after the pair
    // forces (all pair forces known). Everything else touches only a thread's own grains; thread
    // 0 owns the walls and the wall bookkeeping, so no other barrier is needed. The end of a step
    // (gather, second kick) and the start of the next (first kick, drift) run in one pass over a
    // thread's grains, with the same operations in the same order as two passes.
    bool stop_requested = false;
    std::function<void(int)> body = [&](int tid) {
      const std::size_t tix = static_cast<std::size_t>(tid);
      StepView K = view();
      // Own grains in the pair phase [pb, pe) and in the end phase [eb, ee).
      std::size_t pb = 0, pe = 0, eb = 0, ee = 0;
      auto own = [&] {
        pb = I->pair_share.split[tix];
        pe = I->pair_share.split[tix + 1];
        eb = I->end_share.split[tix];
        ee = I->end_share.split[tix + 1];
      };
      own();
      const double hdt = 0.5 * dt;
      double md = kick_drift(K, eb, ee, hdt, dt);
      if (tid == 0) md = std::max(md, walls_start<M>(K));
      // Each thread's time at work (not waiting) in each phase: between list rebuilds, by which
      // the next rebuild balances the shares with several threads (results never depend on
      // them), and in total for phase_times(). Four clock reads per step; 28 ns each on the
      // development VM, about 0.5 % of a 23 us step.
      using Clock = std::chrono::steady_clock;
      Clock::duration busy_pairs{}, busy_end{};
      Clock::duration sum_pairs{}, sum_end{}, sum_rebuild{};
      const auto loop_start = Clock::now();
      for (std::uint64_t k = 0;; ++k) {
        I->max_disp2[tix].v = md;
        team.barrier(tid);
        // Every thread reaches the same decisions from the same numbers.
        double mx = 0;
        for (int t = 0; t < nt; ++t) mx = std::max(mx, I->max_disp2[static_cast<std::size_t>(t)].v);
        if (mx > half_skin2) {
          const auto r0 = Clock::now();
          rebuild_now(tid);
          sum_rebuild += Clock::now() - r0;
          busy_pairs = busy_end = Clock::duration{};
          K = view();
          own();
        }
        // Pair forces of own grains (as first grain of a pair).
        const auto t0 = Clock::now();
        pair_forces(K, pb, pe);
        if constexpr (Forcing) forcing_terms(K, pb, pe);
        if (tid == 0) stop_requested = stop != nullptr && *stop != 0;
        const auto t1 = Clock::now();
        team.barrier(tid);
        const bool last = stop_requested || k + 1 == nsteps;
        // Gather, body forces and second kick of own grains; unless this was the last step,
        // also the first kick and drift of the next step.
        const auto t2 = Clock::now();
        md = last ? end_step<Friction, Forcing, External, false>(K, eb, ee, hdt, dt)
                  : end_step<Friction, Forcing, External, true>(K, eb, ee, hdt, dt);
        if (tid == 0) {
          if constexpr (M != WallMode::kNone) {
            for (std::size_t p = nf; p < n; ++p) {
              double gx, gz, gt;
              gather_wall<Friction>(K, p, gx, gz, gt);
              K.f[p] = Vec2{gx, gz};
              K.tq[p] = gt;
            }
            wall_kick<M>(true);
          }
          ++done;
          ++s->step;
          if (!last) md = std::max(md, walls_start<M>(K));
        }
        const auto t3 = Clock::now();
        sum_pairs += t1 - t0;
        sum_end += t3 - t2;
        busy_pairs += t1 - t0;
        busy_end += t3 - t2;
        I->pair_share.busy[tix].v = std::chrono::duration<double>(busy_pairs).count();
        I->end_share.busy[tix].v = std::chrono::duration<double>(busy_end).count();
        if (last) break;
      }
      using Sec = std::chrono::duration<double>;
      System::PhaseTimes& pt = I->phase[tix].t;
      pt.pairs += Sec(sum_pairs).count();
      pt.end += Sec(sum_end).count();
      pt.rebuild += Sec(sum_rebuild).count();
      pt.total += Sec(Clock::now() - loop_start).count();
    };
    team.run(body);
    return done;
  }
};

}  // namespace

void System::invalidate_forces() {
  auto& I = *impl_;
  // The caller may have edited the State: read it again (springs: those of the current list).
  const std::vector<State::History> h = I.current_history();
  I.import_state();
  const bool pz = drive_.mode == WallMode::kNone;
  I.wrap(pz);
  const std::vector<State::History> none;
  I.rebuild(false, pz, contact_.mu_p > 0 ? h : none);
  Stepper st{&I, &state_, contact_, drive_, dt_};
  StepView K = st.view();
  const std::size_t n = I.n, nf = I.nf;
  // Initial forces with zero increment of the tangential springs.
  StepView K0 = K;
  K0.pa.dt = 0;
  pair_forces(K0, 0, nf);
  const bool forcing = drive_.mode != WallMode::kNone && drive_.g != 0;
  if (forcing) forcing_terms(K, 0, nf);
  gather_sums(K, 0, nf);
  for (std::size_t p = 0; p < n; ++p) {
    double gx, gz, gt;
    if (p < nf) {
      gx = I.sums[p].fx;
      gz = I.sums[p].fz;
      gt = contact_.mu_p > 0 ? -I.g[p].r * I.sums[p].ft : 0.0;
    } else if (contact_.mu_p > 0) {
      gather_wall<true>(K, p, gx, gz, gt);
    } else {
      gather_wall<false>(K, p, gx, gz, gt);
    }
    if (p < nf) {
      if (forcing && I.has_external) body_force_one<true, true>(K, p, gx, gz, gt);
      else if (forcing) body_force_one<true, false>(K, p, gx, gz, gt);
      else if (I.has_external) body_force_one<false, true>(K, p, gx, gz, gt);
    }
    K.f[p] = Vec2{gx, gz};
    K.tq[p] = gt;
  }
  state_.forces_valid = true;
  I.export_state();
}

std::uint64_t System::advance(std::uint64_t n, const volatile int* stop) {
  auto& I = *impl_;
  if (!state_.forces_valid) invalidate_forces();
  Stepper st{&I, &state_, contact_, drive_, dt_};
  const bool fr = contact_.mu_p > 0;
  const bool fo = drive_.mode != WallMode::kNone && drive_.g != 0;
  const bool ex = I.has_external;
  // One instantiation per combination: the choice is made here, once, not in the loops.
  auto by_mode = [&](auto fr_tag, auto fo_tag, auto ex_tag) -> std::uint64_t {
    constexpr bool f = decltype(fr_tag)::value, o = decltype(fo_tag)::value, x = decltype(ex_tag)::value;
    switch (drive_.mode) {
      case WallMode::kNone: return st.run<f, o, x, WallMode::kNone>(n, stop);
      case WallMode::kVelocity: return st.run<f, o, x, WallMode::kVelocity>(n, stop);
      case WallMode::kStress: return st.run<f, o, x, WallMode::kStress>(n, stop);
      case WallMode::kFixed: return st.run<f, o, x, WallMode::kFixed>(n, stop);
    }
    return 0;
  };
  using T = std::true_type;
  using F = std::false_type;
  std::uint64_t done = 0;
  if (fr) {
    if (fo) done = ex ? by_mode(T{}, T{}, T{}) : by_mode(T{}, T{}, F{});
    else done = ex ? by_mode(T{}, F{}, T{}) : by_mode(T{}, F{}, F{});
  } else {
    if (fo) done = ex ? by_mode(F{}, T{}, T{}) : by_mode(F{}, T{}, F{});
    else done = ex ? by_mode(F{}, F{}, T{}) : by_mode(F{}, F{}, F{});
  }
  // The State in the caller's order, with the springs of current contacts (checkpoints).
  I.export_state();
  return done;
}

}  // namespace nlrheo::dem
