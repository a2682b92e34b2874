// The schedule of a DEM job (job_schedule.hpp).
#include "job_schedule.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace nlrheo::dem::detail {

JobSchedule plan_schedule(const ShearCellScene& sc, const State& state, ParamReader& reader) {
  JobSchedule s;
  s.contact = contact_params(sc);
  s.t_c = shortest_contact_time(state, s.contact);
  if (sc.dt > 0) {
    s.contact.n_c = s.t_c / sc.dt;
    if (s.contact.n_c < 10)
      reader.fail("dem.dt", fmt::format("must be <= t_c/10 = {:.4g} (t_c = {:.4g} of the stiffest pair at "
                                        "k_n/P = {:g}); Verlet is inaccurate or unstable beyond",
                                        s.t_c / 10, s.t_c, sc.kn_over_P));
  }
  const double dt = s.t_c / s.contact.n_c;
  s.dt = dt;

  const auto to_steps = [&](double t) { return static_cast<std::uint64_t>(std::llround(t / dt)); };
  s.transient = static_cast<std::uint64_t>(std::ceil(sc.t_transient / dt - 1e-9));
  s.sample_steps = std::max<std::uint64_t>(1, to_steps(sc.sample_every));
  if (sc.steps > 0) {
    s.total = static_cast<std::uint64_t>(sc.steps);
    if (s.transient >= s.total)
      reader.fail("run.t_transient", fmt::format("must be shorter than run.steps * dt = {:.4g}",
                                                 static_cast<double>(s.total) * dt));
  } else {
    // The averaging window: whole samples.
    std::uint64_t avg = static_cast<std::uint64_t>(std::ceil(sc.t_average / dt - 1e-9));
    avg = (avg + s.sample_steps - 1) / s.sample_steps * s.sample_steps;
    s.total = s.transient + avg;
  }
  s.n_samples = (s.total - s.transient) / s.sample_steps;
  if (s.n_samples < static_cast<std::uint64_t>(sc.blocks))
    reader.fail("measure.blocks", fmt::format("must be <= the number of samples ({}) = averaging "
                                              "window / run.sample_every",
                                              s.n_samples));
  s.checkpoint_steps =
      sc.checkpoint_every > 0 ? std::max<std::uint64_t>(1, to_steps(sc.checkpoint_every)) : 0;
  return s;
}

}  // namespace nlrheo::dem::detail
