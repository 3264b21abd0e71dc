// SimWorld's CCD: the line sets, rendered per unit on the render pool.
#include "sim_world_impl.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <stdexcept>

namespace ypsrig::drivers::sim {

// ---------------------------------------------------------- the pool ----

RenderPool::RenderPool(std::size_t workers) {
  for (std::size_t i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
}

RenderPool::~RenderPool() {
  {
    std::lock_guard lock(m_);
    stop_ = true;
    urgent_.clear();
    later_.clear();
  }
  wake_.notify_all();
  for (auto& t : threads_) t.join();
}

void RenderPool::submit(std::function<void()> task, bool urgent) {
  {
    std::lock_guard lock(m_);
    (urgent ? urgent_ : later_).push_back(std::move(task));
  }
  wake_.notify_one();
}

void RenderPool::run_front(std::unique_lock<std::mutex>& lock,
                           std::deque<std::function<void()>>& queue) {
  auto task = std::move(queue.front());
  queue.pop_front();
  lock.unlock();
  task();
  lock.lock();
  changed_.notify_all();
}

void RenderPool::help_until(const std::function<bool()>& done) {
  std::unique_lock lock(m_);
  while (!done()) {
    if (urgent_.empty())
      changed_.wait(lock);
    else
      run_front(lock, urgent_);
  }
}

void RenderPool::work() {
  std::unique_lock lock(m_);
  for (;;) {
    wake_.wait(lock, [this] { return stop_ || !urgent_.empty() || !later_.empty(); });
    if (stop_) return;
    run_front(lock, urgent_.empty() ? later_ : urgent_);
  }
}

// ------------------------------------------------------------------ CCD ----

Nanoseconds SimWorld::readout_time() const {
  const double s = 4.0 * config_.sensor_as_built.ccd.raw_elements / config_.optics.master_clock_hz;
  return Nanoseconds(static_cast<Nanoseconds::rep>(std::llround(s * 1e9)));
}


namespace {
Vec3 mirror(const Vec3& p, const Vec3& point, const Vec3& normal) {
  const Vec3 n = normal.normalized();
  return p - 2.0 * (p - point).dot(n) * n;
}
}  // namespace

RenderedLines SimWorld::render_lines(Microseconds integration) {
  return render_lines(integration, clock_.now());
}

RenderedLines SimWorld::render_lines(Microseconds integration, Nanoseconds end) {
  start_render(integration, end);
  return collect_render();
}

void SimWorld::start_render(Microseconds integration, Nanoseconds end) {
  std::unique_lock lock(mu_);
  impl_->render_free.wait(lock, [this] { return !impl_->render_busy; });
  const double t = seconds(std::min(end, clock_.now()));
  impl_->update(t);
  const SimOptics& o = config_.optics;
  const solver::Sensor& sensor = config_.sensor_as_built;
  // In motion during the exposure: the pose at mid-exposure, and each
  // emitter's travel over the exposure in the body frame (the smear). At rest
  // (no profile running in it) the pose at its end, as always.
  const double t_start = t - seconds(integration);
  bool moving = false;
  for (const auto& s : impl_->axes) moving = moving || s.profile_running(t_start);
  const double t_pose = moving ? 0.5 * (t_start + t) : t;
  const Rigid T_body_world = true_world_body(config_, impl_->axes, t_pose).inverse();
  Rigid T_body_world_start, T_body_world_end;
  if (moving) {
    T_body_world_start = true_world_body(config_, impl_->axes, t_start).inverse();
    T_body_world_end = true_world_body(config_, impl_->axes, t).inverse();
  }
  auto emitter = [&](const Vec3& p_world, double e_per_s) {
    solver::LineEmitter em{T_body_world.apply(p_world), e_per_s, o.led_diameter_mm};
    if (moving && t > t_start)
      em.v_body_mm_per_s =
          (T_body_world_end.apply(p_world) - T_body_world_start.apply(p_world)) / (t - t_start);
    return em;
  };
  Impl::Render& job = impl_->render;
  job.n = impl_->renders++;

  // Which LEDs emit, and how much (flicker drawn per line set, one draw per
  // LED: a stable stream). The draws only matter to a lit flickering LED;
  // without one the generator is not even seeded (312 words per set).
  bool flickers = false;
  for (std::size_t i = 0; i < config_.leds.size(); ++i)
    flickers = flickers ||
               (impl_->led_on[i] && impl_->led_fault[i].kind == LedFaultKind::kFlickering);
  std::optional<std::mt19937_64> flicker;
  if (flickers) flicker.emplace(stream_seed(config_.seed, kFlickerStream, job.n));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<double> emit(config_.leds.size(), 0.0);
  for (std::size_t i = 0; i < config_.leds.size(); ++i) {
    const double draw = flicker ? uni(*flicker) : 1.0;
    if (!impl_->led_on[i]) continue;
    const LedFault& f = impl_->led_fault[i];
    double k = config_.leds[i].brightness;
    switch (f.kind) {
      case LedFaultKind::kNone:
        break;
      case LedFaultKind::kDead:
        k = 0;
        break;
      case LedFaultKind::kWeak:
        k *= f.weak_factor;
        break;
      case LedFaultKind::kFlickering:
        if (draw < f.flicker_off_probability) k = 0;
        break;
    }
    emit[i] = k * o.led_intensity_e_per_s;
  }
  job.emitters.clear();
  for (std::size_t i = 0; i < emit.size(); ++i) {
    if (emit[i] <= 0) continue;
    const Vec3& p = config_.leds[i].position_world_mm;
    job.emitters.push_back(emitter(p, emit[i]));
  }
  for (const auto& m : impl_->mirrors) {
    if (m.led >= emit.size() || emit[m.led] <= 0) continue;
    const Vec3 ghost =
        mirror(config_.leds[m.led].position_world_mm, m.plane_point_world_mm, m.plane_normal_world);
    job.emitters.push_back(emitter(ghost, emit[m.led] * m.relative_intensity));
  }

  job.rc = solver::RenderConditions{};
  job.rc.integration_s = seconds(integration);
  job.rc.ambient_e_per_px_per_s = impl_->ambient;
  job.rc.optics = o.lens;
  job.rc.stray = impl_->lens_ghost;
  job.stray = impl_->stray;

  const auto& ccd = sensor.ccd;
  const std::size_t units = sensor.size();
  job.out = RenderedLines{};
  job.out.lines.assign(units,
                       std::vector<std::uint16_t>(static_cast<std::size_t>(ccd.raw_elements)));
  impl_->expected.resize(units);
  job.saturated.assign(units, 0);
  // One task per unit, each on its own buffers and noise stream; they read
  // the scene above and what is constant after construction.
  if (!impl_->pool) {
    const std::size_t cores = std::max(1u, std::thread::hardware_concurrency());
    const std::size_t threads =
        std::min(units, config_.render_threads > 0 ? config_.render_threads : cores);
    // The caller renders too (collect_render): one worker fewer.
    impl_->pool = std::make_unique<RenderPool>(threads - 1);
  }
  RenderPool& pool = *impl_->pool;
  Impl& m = *impl_;
  const auto raw = static_cast<std::size_t>(ccd.raw_elements);
  m.normals.resize(units);
  using State = Impl::Normals::State;
  const std::uint64_t n = job.n;
  // Draws unit u's normals of set k into `slot`, which the caller marked
  // kDrawing (its own until it is kReady); with the pool's lock `plock`
  // held on entry and on return.
  auto draw = [this, raw](std::unique_lock<std::mutex>& plock, Impl::Normals& slot,
                          std::size_t u, std::uint64_t k, std::condition_variable& changed) {
    plock.unlock();
    slot.z.resize(raw);
    solver::line_noise_normals(stream_seed(config_.seed, kCcdUnitStream + u, k), slot.z);
    plock.lock();
    slot.state = State::kReady;
    changed.notify_all();
  };
  // A worker's task: unit u's normals of set k, unless a render drew them
  // itself or the slot went to another set.
  auto draw_normals = [&m, &pool, draw](std::size_t u, std::uint64_t k) {
    Impl::Normals& slot = m.normals[u][k & 1];
    std::unique_lock plock(pool.mutex());
    if (slot.n != k || slot.state != State::kQueued) return;
    slot.state = State::kDrawing;
    draw(plock, slot, u, k, pool.changed());
  };
  // Set k's normals of unit u for its render: drawn ahead, being drawn (wait
  // for them), queued or not asked for (draw them here).
  auto normals_of = [&m, &pool, draw](std::size_t u,
                                      std::uint64_t k) -> const std::vector<double>& {
    Impl::Normals& slot = m.normals[u][k & 1];
    std::unique_lock plock(pool.mutex());
    if (slot.n != k || slot.state == State::kEmpty) {
      pool.changed().wait(plock, [&] { return slot.state != State::kDrawing; });
      slot.n = k;
      slot.state = State::kQueued;
    }
    if (slot.state == State::kQueued) {
      slot.state = State::kDrawing;
      draw(plock, slot, u, k, pool.changed());
    } else {
      pool.changed().wait(plock, [&] { return slot.state == State::kReady; });
    }
    return slot.z;
  };
  auto render_unit = [this, &m, &pool, normals_of](std::size_t u, std::uint64_t k) {
    const Impl::Render& r = m.render;
    const solver::Sensor& built = config_.sensor_as_built;
    const solver::CcdGeometry& chip = built.ccd;
    const solver::Tcd1304Electronics& el = m.unit_electronics[u];
    std::vector<double>& e = m.expected[u];  // reused: no allocation per line
    e.resize(static_cast<std::size_t>(chip.effective_pixels));
    solver::expected_electrons(built.units[u], chip, r.emitters, r.rc, el, m.fixed_patterns[u], e);
    for (const auto& s : r.stray) {
      if (s.unit != u || s.sigma_px <= 0) continue;
      for (int j = 0; j < chip.effective_pixels; ++j) {
        const double z = (j - s.center_px) / s.sigma_px;
        e[j] += s.peak_e_per_px_per_s * r.rc.integration_s * std::exp(-0.5 * z * z);
      }
    }
    // The task's own elements of `out` and `saturated`: no other task writes them.
    auto& out = m.render.out.lines[u];
    solver::render_raw_line_from_expected(e, chip, r.rc, el,
                                          stream_seed(config_.seed, kCcdUnitStream + u, k), out,
                                          normals_of(u, k));
    // (SIMD max: the same answer as a scan, the means are never NaN.)
    if (!e.empty() &&
        Eigen::Map<const Eigen::ArrayXd>(e.data(), static_cast<Eigen::Index>(e.size()))
                .maxCoeff() >= el.full_well_e)
      m.render.saturated[u] = 1;
    std::lock_guard plock(pool.mutex());
    m.normals[u][k & 1].state = State::kEmpty;
    --m.render_unfinished;
  };
  {
    std::lock_guard plock(pool.mutex());
    m.render_unfinished = units;
  }
  for (std::size_t u = 0; u < units; ++u)
    pool.submit([render_unit, u, n] { render_unit(u, n); }, true);
  impl_->render_busy = true;
  // The next set's noise, drawn by a worker while this one is collected and
  // the caller computes (one slot per unit and parity: the previous user of
  // this one, the set before this, is collected).
  if (pool.workers() == 0) return;
  for (std::size_t u = 0; u < units; ++u) {
    {
      std::unique_lock plock(pool.mutex());
      Impl::Normals& slot = m.normals[u][(n + 1) & 1];
      pool.changed().wait(plock, [&] { return slot.state != State::kDrawing; });
      slot.n = n + 1;
      slot.state = State::kQueued;
    }
    pool.submit([draw_normals, u, k = n + 1] { draw_normals(u, k); }, false);
  }
}

RenderedLines SimWorld::collect_render() {
  RenderPool* pool;
  {
    std::lock_guard lock(mu_);
    if (!impl_->render_busy) throw std::logic_error("SimWorld::collect_render without a render");
    pool = impl_->pool.get();
  }
  // Outside the mutex: the world answers other calls while the lines render.
  Impl& m = *impl_;
  pool->help_until([&m] { return m.render_unfinished == 0; });
  std::lock_guard lock(mu_);
  RenderedLines out = std::move(impl_->render.out);
  out.saturated = std::any_of(impl_->render.saturated.begin(), impl_->render.saturated.end(),
                              [](char c) { return c != 0; });
  impl_->render_busy = false;
  impl_->render_free.notify_all();
  return out;
}

}  // namespace ypsrig::drivers::sim
