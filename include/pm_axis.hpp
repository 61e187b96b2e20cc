// pm_axis.hpp: header-only C++17 wrapper of the pm-axis C ABI (pm_axis.h). Move-only RAII classes over
// the C handles; constructors throw pmx::Error (status and message), also when the library's ABI is not
// this header's; step() returns a pmx_status and never throws, for a real-time loop.
// Threading: those of pm_axis.h. The const methods only read the handle (any number of threads may call
// them at once); a non-const method (reset, step, set_state, ...) must not run beside any other call on
// the same object: a monitoring thread that polls status() of an object that a real-time thread steps
// takes the caller's lock (or reads a copy the stepping thread publishes). pmx::Runner publishes that
// copy itself: its status() and timing() may be called from any thread while it runs, stop() also from a
// signal handler.
#ifndef PM_AXIS_HPP
#define PM_AXIS_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

#include "pm_axis.h"

namespace pmx {

/// A measurement (x_S, v_S, p_l, p_r): m, m/s, Pa, Pa.
using Measurement = std::array<double, PMX_MEASUREMENT_LEN>;
/// A command (s_l, s_r), spool positions in [-1, 1].
using Command = std::array<double, PMX_COMMAND_LEN>;
/// A plant state (x_S, v_S, p_l, p_r, s_l, s_r).
using State = std::array<double, PMX_STATE_LEN>;

/// A failed construction (or a failed call of the throwing helpers): the status and the message.
class Error : public std::runtime_error {
public:
    Error(pmx_status status, const std::string& message)
        : std::runtime_error(message), status_(status) {}
    pmx_status status() const noexcept { return status_; }

private:
    pmx_status status_;
};

namespace detail {
constexpr std::size_t kErrLen = 512;

template <class H, class Free>
class Handle {
public:
    Handle() noexcept = default;
    explicit Handle(H* h) noexcept : h_(h) {}
    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;
    Handle(Handle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
    Handle& operator=(Handle&& o) noexcept {
        if (this != &o) {
            Free{}(h_);
            h_ = std::exchange(o.h_, nullptr);
        }
        return *this;
    }
    ~Handle() { Free{}(h_); }
    H* get() const noexcept { return h_; }

private:
    H* h_ = nullptr;
};

struct FreeConfig { void operator()(pmx_config* h) const noexcept { pmx_config_free(h); } };
struct FreeController { void operator()(pmx_controller* h) const noexcept { pmx_controller_free(h); } };
struct FreeSupervisor { void operator()(pmx_supervisor* h) const noexcept { pmx_supervisor_free(h); } };
struct FreePlant { void operator()(pmx_plant* h) const noexcept { pmx_plant_free(h); } };
struct FreeRig { void operator()(pmx_rig* h) const noexcept { pmx_rig_free(h); } };
struct FreeRunner { void operator()(pmx_runner* h) const noexcept { pmx_runner_free(h); } };

/// Throws Error unless the library's ABI (`pmx_abi_version()`) is this header's `PMX_ABI_VERSION`.
inline void check_abi() {
    const std::uint32_t lib = pmx_abi_version();
    if (lib != PMX_ABI_VERSION) {
        throw Error(PMX_INVALID_INPUT, "libpm_axis has ABI version " + std::to_string(lib) +
                                           ", this pm_axis.hpp needs " + std::to_string(PMX_ABI_VERSION) +
                                           ": build against the headers of the library you link");
    }
}

/// The text of a failed read-only call (which stores no message, see pm_axis.h): what failed and why.
inline std::string query_failed(const char* what, pmx_status s) {
    const char* why = s == PMX_NULL_ARGUMENT      ? "a NULL handle or argument"
                      : s == PMX_BUFFER_TOO_SMALL ? "a buffer too small"
                      : s == PMX_INVALID_INPUT    ? "an invalid argument"
                                                  : "an internal error";
    return std::string(what) + " failed: " + why;
}

/// Calls a C constructor `make(out, err, err_len)` after the ABI check; throws Error on failure.
template <class H, class Make>
H* construct(Make make) {
    check_abi();
    H* out = nullptr;
    char err[kErrLen] = {0};
    pmx_status s = make(&out, err, sizeof err);
    if (s != PMX_OK) throw Error(s, err);
    return out;
}

/// The last-error text of a handle through its `*_last_error` function.
template <class H, class F>
std::string last_error(const H* h, F f) {
    std::string s(f(h, nullptr, 0), '\0');
    f(h, s.data(), s.size() + 1);
    return s;
}
}  // namespace detail

/// The package version, the same as `pm-axis --version`.
inline std::string version() { return pmx_version(); }

/// A validated scenario (the same TOML and built-ins as pm-axis).
class Config {
public:
    /// A built-in scenario: nominal, rig, rig_no_observer, rig_hard, rig_hard_no_observer.
    static Config builtin(const std::string& name) {
        return Config(detail::construct<pmx_config>([&](pmx_config** o, char* e, std::size_t n) {
            return pmx_config_builtin(name.c_str(), o, e, n);
        }));
    }
    /// A scenario from its TOML text.
    static Config from_toml(const std::string& toml) {
        return Config(detail::construct<pmx_config>([&](pmx_config** o, char* e, std::size_t n) {
            return pmx_config_from_toml(toml.data(), toml.size(), o, e, n);
        }));
    }
    /// Inner sample time Dt, s.
    double inner_sample_time() const noexcept { return pmx_config_inner_sample_time(get()); }
    /// The scenario's duration, s.
    double duration() const noexcept { return pmx_config_duration(get()); }
    /// The number of inner samples of the scenario's run.
    std::size_t sample_count() const noexcept { return pmx_config_sample_count(get()); }
    const pmx_config* get() const noexcept { return h_.get(); }

private:
    explicit Config(pmx_config* h) : h_(h) {}
    detail::Handle<pmx_config, detail::FreeConfig> h_;
};

/// The cascade (AxisController) of a scenario.
class Controller {
public:
    explicit Controller(const Config& c)
        : h_(detail::construct<pmx_controller>([&](pmx_controller** o, char* e, std::size_t n) {
              return pmx_controller_new(c.get(), o, e, n);
          })) {}
    /// The plant's start state (rest at the reference's start, pressures at (47)); throws Error on failure.
    State start_state() const {
        State s{};
        const pmx_status st = pmx_controller_start_state(h_.get(), s.data(), s.size());
        if (st != PMX_OK) throw Error(st, detail::query_failed("pmx_controller_start_state", st));
        return s;
    }
    /// Restarts at t = 0; never throws.
    pmx_status reset(const Measurement& m) noexcept { return pmx_controller_reset(h_.get(), m.data()); }
    /// One inner sample; `command` is written only on PMX_OK. Never throws, allocates nothing.
    pmx_status step(double t, const Measurement& m, Command& command) noexcept {
        return pmx_controller_step(h_.get(), t, m.data(), command.data());
    }
    /// The last failed call's message (allocates: not for the real-time path).
    std::string last_error() const { return detail::last_error(h_.get(), pmx_controller_last_error); }
    pmx_controller* get() const noexcept { return h_.get(); }

private:
    detail::Handle<pmx_controller, detail::FreeController> h_;
};

/// The supervisor around the cascade of a scenario.
class Supervisor {
public:
    explicit Supervisor(const Config& c)
        : h_(detail::construct<pmx_supervisor>([&](pmx_supervisor** o, char* e, std::size_t n) {
              return pmx_supervisor_new(c.get(), o, e, n);
          })) {}
    pmx_status reset(const Measurement& m) noexcept { return pmx_supervisor_reset(h_.get(), m.data()); }
    /// One step; finite commands whatever the measurement; fails only for a bad t. Never throws.
    pmx_status step(double t, const Measurement& m, Command& command) noexcept {
        return pmx_supervisor_step(h_.get(), t, m.data(), command.data());
    }
    pmx_status reset_fault() noexcept { return pmx_supervisor_reset_fault(h_.get()); }
    /// The status snapshot (allocates nothing; never throws: check the returned status).
    pmx_status status(pmx_supervisor_report& out) const noexcept {
        out.size = sizeof out;
        return pmx_supervisor_status(h_.get(), &out);
    }
    std::string last_error() const { return detail::last_error(h_.get(), pmx_supervisor_last_error); }
    pmx_supervisor* get() const noexcept { return h_.get(); }

private:
    detail::Handle<pmx_supervisor, detail::FreeSupervisor> h_;
};

/// The truth plant of a scenario.
class Plant {
public:
    explicit Plant(const Config& c)
        : h_(detail::construct<pmx_plant>([&](pmx_plant** o, char* e, std::size_t n) {
              return pmx_plant_new(c.get(), o, e, n);
          })) {}
    pmx_status set_state(const State& s) noexcept { return pmx_plant_set_state(h_.get(), s.data(), s.size()); }
    /// The state into `out` (written only on PMX_OK). Never throws, allocates nothing.
    pmx_status state(State& out) const noexcept { return pmx_plant_state(h_.get(), out.data(), out.size()); }
    /// The state; throws Error on failure (never a state of zeros in its place).
    State state() const {
        State s{};
        const pmx_status st = state(s);
        if (st != PMX_OK) throw Error(st, detail::query_failed("pmx_plant_state", st));
        return s;
    }
    pmx_status step(double s_l, double s_r, double dt) noexcept { return pmx_plant_step(h_.get(), s_l, s_r, dt); }
    pmx_status step(const Command& c, double dt) noexcept { return step(c[0], c[1], dt); }
    double time() const noexcept { return pmx_plant_time(h_.get()); }
    std::string last_error() const { return detail::last_error(h_.get(), pmx_plant_last_error); }
    pmx_plant* get() const noexcept { return h_.get(); }

private:
    detail::Handle<pmx_plant, detail::FreePlant> h_;
};

/// The simulated rig of a scenario (measuring chain, noise, faults) with the run's metrics.
class Rig {
public:
    explicit Rig(const Config& c)
        : h_(detail::construct<pmx_rig>([&](pmx_rig** o, char* e, std::size_t n) {
              return pmx_rig_new(c.get(), o, e, n);
          })) {}
    pmx_status measure(Measurement& m) noexcept { return pmx_rig_measure(h_.get(), m.data()); }
    pmx_status advance(const Command& c) noexcept { return pmx_rig_advance(h_.get(), c.data()); }
    double time() const noexcept { return pmx_rig_time(h_.get()); }
    pmx_status metrics(pmx_metrics& out) const noexcept {
        out.size = sizeof out;
        return pmx_rig_metrics(h_.get(), &out);
    }
    std::string last_error() const { return detail::last_error(h_.get(), pmx_rig_last_error); }
    pmx_rig* get() const noexcept { return h_.get(); }

private:
    detail::Handle<pmx_rig, detail::FreeRig> h_;
};

/// A driver in C++ (the plant side of the runner): derive and implement read() and write(), which the
/// runner calls from its loop thread once per cycle each (the real-time rules of pmx_io in pm_axis.h).
/// The object must outlive the Runner that uses it; the runner never deletes it.
class Io {
public:
    virtual ~Io() = default;
    /// The measurement now (NaN for a reading that did not come); a status other than PMX_OK ends the run
    /// in the safe stop.
    virtual pmx_status read(Measurement& m) noexcept = 0;
    /// Applies the commands until the next write.
    virtual pmx_status write(const Command& c) noexcept = 0;
    /// True if the loop keeps to the wall clock (hardware).
    virtual bool paced() const noexcept { return true; }
    /// The period the driver requires, s (0: none).
    virtual double period() const noexcept { return 0.0; }
    /// True for a driver that owns the clock: its read() returns with each sample of its hardware and
    /// the runner times the loop by now() instead of sleeping.
    virtual bool owns_clock() const noexcept { return false; }
    /// The driver's clock, s (monotonic), when it owns the clock.
    virtual double now() noexcept { return 0.0; }
    /// The C view of this driver, for pmx_runner_new.
    pmx_io c_io() noexcept {
        pmx_io io{};
        io.version = PMX_IO_VERSION;
        io.paced = paced();
        io.period = period();
        io.user = this;
        io.read = [](void* u, double* m) noexcept -> std::int32_t {
            Measurement y{};
            const pmx_status s = static_cast<Io*>(u)->read(y);
            for (std::size_t i = 0; i < y.size(); ++i) m[i] = y[i];
            return static_cast<std::int32_t>(s);
        };
        io.write = [](void* u, const double* c) noexcept -> std::int32_t {
            return static_cast<std::int32_t>(static_cast<Io*>(u)->write(Command{c[0], c[1]}));
        };
        io.close = nullptr;
        io.now = nullptr;
        if (owns_clock()) io.now = [](void* u) noexcept { return static_cast<Io*>(u)->now(); };
        return io;
    }
};

/// The built-in driver of the simulated rig of `c` (pmx_io_sim_rig); give it to one Runner, which closes
/// it. Throws Error on failure.
inline pmx_io sim_rig_io(const Config& c, bool realtime) {
    detail::check_abi();
    pmx_io io{};
    char err[detail::kErrLen] = {0};
    const pmx_status s = pmx_io_sim_rig(c.get(), realtime, &io, err, sizeof err);
    if (s != PMX_OK) throw Error(s, err);
    return io;
}

/// The built-in driver of a rig server at `host:port` (pmx_io_udp, docs/udp.md), connected within
/// `timeout` s; give it to one Runner, which closes it. Throws Error when no server answers.
inline pmx_io udp_io(const std::string& host, std::uint16_t port, double timeout = 2.0) {
    detail::check_abi();
    pmx_io io{};
    char err[detail::kErrLen] = {0};
    const pmx_status s = pmx_io_udp(host.c_str(), port, timeout, &io, err, sizeof err);
    if (s != PMX_OK) throw Error(s, err);
    return io;
}

/// The real-time runner (pmx_runner): a copy of a controller or a supervisor, a driver, a fixed period,
/// the safe stop, the recording. Constructors throw Error; the rest returns a pmx_status.
class Runner {
public:
    /// pmx_runner_options_init's defaults for `period` s.
    static pmx_runner_options options(double period) noexcept {
        pmx_runner_options o{};
        pmx_runner_options_init(&o, period);
        return o;
    }
    Runner(const Supervisor& s, const pmx_io& io, const pmx_runner_options& o)
        : h_(make(nullptr, s.get(), io, o)) {}
    Runner(const Controller& c, const pmx_io& io, const pmx_runner_options& o)
        : h_(make(c.get(), nullptr, io, o)) {}
    Runner(const Supervisor& s, Io& io, const pmx_runner_options& o) : Runner(s, io.c_io(), o) {}
    Runner(const Controller& c, Io& io, const pmx_runner_options& o) : Runner(c, io.c_io(), o) {}
    /// Runs for `seconds` (blocking); how it ended (pmx_runner_run).
    pmx_status run(double seconds) noexcept { return pmx_runner_run(h_.get(), seconds); }
    /// Starts in the background for `seconds` (INFINITY: until stop()).
    pmx_status start(double seconds = INFINITY) noexcept { return pmx_runner_start(h_.get(), seconds); }
    /// Asks for the safe stop: any thread, also a signal handler.
    void stop() const noexcept { pmx_runner_stop(h_.get()); }
    /// Waits for a started run; how it ended.
    pmx_status wait() noexcept { return pmx_runner_wait(h_.get()); }
    bool running() const noexcept { return pmx_runner_running(h_.get()); }
    /// The loop's latest snapshot (any thread).
    pmx_status status(pmx_runner_report& out) const noexcept {
        out.size = sizeof out;
        return pmx_runner_status(h_.get(), &out);
    }
    /// The timing of the current or last run (any thread).
    pmx_status timing(pmx_runner_timing& out) const noexcept {
        out.size = sizeof out;
        return pmx_runner_stats(h_.get(), &out);
    }
    /// What learning does in the runner's controller (between runs).
    pmx_status learning(pmx_learning_report& out) const noexcept {
        out.size = sizeof out;
        return pmx_runner_learning(h_.get(), &out);
    }
    /// The learned model as a self-contained scenario TOML of `c` (between runs); throws Error.
    std::string learned_toml(const Config& c) const {
        std::size_t need = 0;
        char probe[1] = {0};
        pmx_status s = pmx_runner_learned_toml(h_.get(), c.get(), probe, sizeof probe, &need);
        if (s == PMX_BUFFER_TOO_SMALL) {
            std::string out(need, '\0');
            s = pmx_runner_learned_toml(h_.get(), c.get(), out.data(), need + 1, &need);
            if (s == PMX_OK) return out;
        }
        throw Error(s, detail::query_failed("pmx_runner_learned_toml", s));
    }
    /// The live view's HOST:PORT (`pmx_runner_options.live`, the port chosen for 0); throws Error
    /// without a live view.
    std::string live_address() const {
        char buf[128] = {0};
        std::size_t need = 0;
        pmx_status s = pmx_runner_live_address(h_.get(), buf, sizeof buf, &need);
        if (s == PMX_OK) return std::string(buf, need);
        throw Error(s, detail::query_failed("pmx_runner_live_address", s));
    }
    std::string last_error() const { return detail::last_error(h_.get(), pmx_runner_last_error); }
    pmx_runner* get() const noexcept { return h_.get(); }

private:
    static pmx_runner* make(const pmx_controller* c, const pmx_supervisor* s, const pmx_io& io,
                            const pmx_runner_options& o) {
        return detail::construct<pmx_runner>([&](pmx_runner** out, char* e, std::size_t n) {
            return pmx_runner_new(c, s, &io, &o, out, e, n);
        });
    }
    detail::Handle<pmx_runner, detail::FreeRunner> h_;
};

/// The reference (x_d, v_d, a_d, p_Md) a controller follows at `t` s; throws Error on a bad `t`.
inline std::array<double, 4> reference(const Controller& c, double t) {
    std::array<double, 4> r{};
    const pmx_status s = pmx_controller_reference(c.get(), t, r.data());
    if (s != PMX_OK) throw Error(s, detail::query_failed("pmx_controller_reference", s));
    return r;
}

/// The reference the supervised cascade follows at `t` s; throws Error on a bad `t`.
inline std::array<double, 4> reference(const Supervisor& sv, double t) {
    std::array<double, 4> r{};
    const pmx_status s = pmx_supervisor_reference(sv.get(), t, r.data());
    if (s != PMX_OK) throw Error(s, detail::query_failed("pmx_supervisor_reference", s));
    return r;
}

}  // namespace pmx

#endif  // PM_AXIS_HPP
