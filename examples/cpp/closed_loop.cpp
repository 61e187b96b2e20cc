// The rig scenario in C++ through pm_axis.hpp: the same loop as examples/c/closed_loop.c (scenario from
// its TOML text, simulated rig, supervisor, the paper's trajectory) with the RAII wrapper; prints the
// same lines. Usage: closed_loop_cpp [FILE.toml | --builtin NAME]
#include <pm_axis.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

static const char kRigToml[] =
    "# the rig scenario with its supervisor\n"
    "base = \"rig\"\n"
    "[supervisor]\n"
    "enabled = true\n";

int main(int argc, char** argv) {
    try {
        const std::vector<std::string> args(argv + 1, argv + argc);
        pmx::Config cfg = [&] {
            if (args.size() == 2 && args[0] == "--builtin") return pmx::Config::builtin(args[1]);
            if (args.size() == 1) {
                std::ifstream f(args[0], std::ios::binary);
                std::stringstream ss;
                ss << f.rdbuf();
                return pmx::Config::from_toml(ss.str());
            }
            return pmx::Config::from_toml(kRigToml);
        }();
        pmx::Rig rig(cfg);
        pmx::Supervisor sup(cfg);
        const double dt = cfg.inner_sample_time();
        const std::size_t n = cfg.sample_count();
        std::vector<double> step_ns(n);
        pmx::Measurement y{};
        pmx::Command u{};
        if (rig.measure(y) != PMX_OK || sup.reset(y) != PMX_OK) {
            std::fprintf(stderr, "reset: %s\n", sup.last_error().c_str());
            return 1;
        }
        for (std::size_t k = 0; k < n; ++k) {
            const double t = static_cast<double>(k) * dt;
            if (rig.measure(y) != PMX_OK) return 1;
            const auto t0 = std::chrono::steady_clock::now();
            const pmx_status s = sup.step(t, y, u);
            step_ns[k] = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
            if (s != PMX_OK) {
                std::fprintf(stderr, "step at t = %g: %s\n", t, sup.last_error().c_str());
                return 1;
            }
            if (rig.advance(u) != PMX_OK) {
                std::fprintf(stderr, "advance at t = %g: %s\n", t, rig.last_error().c_str());
                return 1;
            }
        }
        pmx_metrics m{};
        pmx_supervisor_report r{};
        if (rig.metrics(m) != PMX_OK || sup.status(r) != PMX_OK) return 1;
        std::sort(step_ns.begin(), step_ns.end());
        std::printf("libpm_axis %s, %zu samples of %g s\n", pmx::version().c_str(), n, dt);
        std::printf("max |e_x| = %.17g mm\n", m.max_abs_ex_mm);
        std::printf("rms e_x = %.17g mm\n", m.rms_ex_mm);
        std::printf("max |e_p| = %.17g bar\n", m.max_abs_ep_bar);
        std::printf("supervisor level max = %d, non_finite = %llu\n", static_cast<int>(r.level_max),
                    static_cast<unsigned long long>(r.counts[3]));
        std::printf("step time: median %.3f us, max %.3f us\n", step_ns[n / 2] * 1e-3, step_ns[n - 1] * 1e-3);
        return 0;
    } catch (const pmx::Error& e) {
        std::fprintf(stderr, "pm_axis error %d: %s\n", static_cast<int>(e.status()), e.what());
        return 1;
    }
}
