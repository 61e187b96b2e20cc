// The whole loop from C++: pmx::Runner with the supervisor and a driver of your own, a pmx::Io subclass
// (here one that drives the simulated rig through pmx::Rig: put your DAQ's read and write in its place).
// Records the run, logs the tracking error from the runner's status and the reference, saves the learned
// model; with --udp HOST:PORT the driver is the rig of a `pm-axis rig-server` in another process instead.
// Usage: runner_cpp [--realtime | --udp HOST:PORT] [--seconds S] [--record FILE.mcap] [--live HOST:PORT]
//                   [--save-model FILE.toml]
#include <pm_axis.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

static const char kLearnToml[] =
    "base = \"rig\"\n"
    "[supervisor]\n"
    "enabled = true\n"
    "[controller.learning]\n"
    "enabled = true\n";

/// A driver: read() and write() are called from the runner's loop thread, once per cycle each.
class RigDriver : public pmx::Io {
public:
    RigDriver(const pmx::Config& c, bool realtime) : rig_(c), realtime_(realtime), dt_(c.inner_sample_time()) {}
    pmx_status read(pmx::Measurement& m) noexcept override { return rig_.measure(m); }
    pmx_status write(const pmx::Command& c) noexcept override { return rig_.advance(c); }
    bool paced() const noexcept override { return realtime_; }
    double period() const noexcept override { return dt_; }

private:
    pmx::Rig rig_;
    bool realtime_;
    double dt_;
};

static pmx::Runner* g_runner = nullptr;
extern "C" void on_signal(int) {
    if (g_runner) g_runner->stop();  // one atomic store: safe in a signal handler
}

int main(int argc, char** argv) {
    bool realtime = false;
    double seconds = 3.0;
    std::string record, save_model, udp, live;
    const std::vector<std::string> args(argv + 1, argv + argc);
    for (std::size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--realtime") {
            realtime = true;
        } else if (args[i] == "--seconds" && i + 1 < args.size()) {
            seconds = std::stod(args[++i]);
        } else if (args[i] == "--udp" && i + 1 < args.size()) {
            udp = args[++i];
        } else if (args[i] == "--record" && i + 1 < args.size()) {
            record = args[++i];
        } else if (args[i] == "--save-model" && i + 1 < args.size()) {
            save_model = args[++i];
        } else if (args[i] == "--live" && i + 1 < args.size()) {
            live = args[++i];
        } else {
            std::fprintf(stderr, "usage: runner_cpp [--realtime] [--seconds S] [--record FILE] [--live HOST:PORT] "
                                 "[--save-model FILE]\n");
            return 2;
        }
    }
    try {
        pmx::Config cfg = pmx::Config::from_toml(kLearnToml);
        pmx::Supervisor sup(cfg);
        RigDriver driver(cfg, realtime);
        pmx_runner_options opt = pmx::Runner::options(cfg.inner_sample_time());
        opt.record_path = record.empty() ? nullptr : record.c_str();
        opt.record_force = true;
        opt.record_scenario = kLearnToml;
        opt.live = live.empty() ? nullptr : live.c_str();
        auto make = [&]() {
            if (udp.empty()) return pmx::Runner(sup, driver, opt);
            const auto colon = udp.rfind(':');
            if (colon == std::string::npos) throw pmx::Error(PMX_INVALID_INPUT, "--udp: must be HOST:PORT");
            const pmx_io io = pmx::udp_io(udp.substr(0, colon), static_cast<std::uint16_t>(std::stoi(udp.substr(colon + 1))));
            try {
                return pmx::Runner(sup, io, opt);
            } catch (...) {
                io.close(io.user);  // refused: the driver is still ours
                throw;
            }
        };
        pmx::Runner runner = make();
        if (!live.empty()) std::fprintf(stderr, "live view: ws://%s\n", runner.live_address().c_str());
        g_runner = &runner;
        std::signal(SIGINT, on_signal);
        if (runner.start(seconds) != PMX_OK) throw pmx::Error(PMX_INVALID_INPUT, runner.last_error());
        double max_ex = 0.0;
        int polls = 0;
        while (runner.running()) {
            pmx_runner_report st{};
            if (runner.status(st) == PMX_OK && st.cycles > 0) {
                const double ex_mm = (st.measurement[0] - pmx::reference(sup, st.t)[0]) * 1e3;
                if (st.t >= 0.5) max_ex = std::max(max_ex, std::fabs(ex_mm));
                ++polls;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
        const pmx_status end = runner.wait();
        g_runner = nullptr;
        if (end != PMX_OK) std::fprintf(stderr, "runner_cpp: the run ended: %s\n", runner.last_error().c_str());
        pmx_runner_timing tm{};
        runner.timing(tm);
        std::printf("cycles %llu, overruns %llu, compute p99 %.1f us\n", static_cast<unsigned long long>(tm.cycles),
                    static_cast<unsigned long long>(tm.overruns), tm.compute_us[1]);
        if (polls > 0) std::printf("largest |e_x| seen by the program after 0.5 s: %.3f mm (%d polls)\n", max_ex, polls);
        pmx_learning_report lr{};
        if (runner.learning(lr) == PMX_OK && lr.enabled)
            std::printf("learning: %llu updates, model in use %d\n", static_cast<unsigned long long>(lr.updates), lr.in_use);
        if (!save_model.empty() && end == PMX_OK) {
            std::ofstream(save_model, std::ios::binary) << runner.learned_toml(cfg);
            std::printf("saved the learned model to %s\n", save_model.c_str());
        }
        return end == PMX_OK ? 0 : 1;
    } catch (const pmx::Error& e) {
        std::fprintf(stderr, "runner_cpp: %s\n", e.what());
        return 1;
    }
}
