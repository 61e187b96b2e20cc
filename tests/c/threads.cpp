// The threading rule of pm_axis.h and pm_axis.hpp, under ThreadSanitizer (tests/test_c_threads.py builds
// this and the library with -fsanitize=thread):
//   locked:   a real-time thread steps a supervisor on the simulated rig while a monitoring thread polls
//             its status and the rig's time, both under the caller's lock (a std::mutex), and two more threads call the
//             const queries of a second supervisor, rig and plant at once without a lock (const calls
//             beside const calls). TSan must find no race, and the monitor must have seen the steps.
//   unlocked: the same monitor without the lock, which the rule forbids: TSan must report the race (the
//             check that the test can see one).
// Usage: threads locked|unlocked. Prints "threads: ok, N polls" on success.
#include <pm_axis.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>

#if defined(PMX_TSAN_SHIMS)
// rustc's LLVM instruments copies as __tsan_memcpy/memset/memmove, which gcc's libtsan (gcc 12) lacks:
// they forward to the libc functions, which libtsan intercepts and checks as range accesses.
extern "C" {
void* __tsan_memcpy(void* d, const void* s, std::size_t n) { return std::memcpy(d, s, n); }
void* __tsan_memmove(void* d, const void* s, std::size_t n) { return std::memmove(d, s, n); }
void* __tsan_memset(void* d, int c, std::size_t n) { return std::memset(d, c, n); }
}
#endif

int main(int argc, char** argv) {
    if (argc != 2 || (std::strcmp(argv[1], "locked") != 0 && std::strcmp(argv[1], "unlocked") != 0)) {
        std::fprintf(stderr, "usage: threads locked|unlocked\n");
        return 2;
    }
    const bool locked = std::strcmp(argv[1], "locked") == 0;
    try {
        pmx::Config cfg = pmx::Config::from_toml("base = \"rig\"\nduration = 0.3\n[supervisor]\nenabled = true\n");
        pmx::Rig rig(cfg);
        pmx::Supervisor sup(cfg);
        pmx::Supervisor idle(cfg);
        pmx::Plant plant(cfg);
        const double dt = cfg.inner_sample_time();
        const std::size_t n = cfg.sample_count();
        std::mutex lock;
        std::atomic<bool> done{false};
        std::atomic<int> failures{0};
        pmx::Measurement y{};
        pmx::Command u{};
        if (rig.measure(y) != PMX_OK || sup.reset(y) != PMX_OK || idle.reset(y) != PMX_OK) {
            std::fprintf(stderr, "start: %s\n", sup.last_error().c_str());
            return 1;
        }
        std::thread stepper([&] {
            for (std::size_t k = 0; k < n; ++k) {
                std::unique_lock<std::mutex> g(lock, std::defer_lock);
                if (locked) g.lock();
                if (rig.measure(y) != PMX_OK || sup.step(static_cast<double>(k) * dt, y, u) != PMX_OK ||
                    rig.advance(u) != PMX_OK) {
                    failures.fetch_add(1);
                }
                if (g.owns_lock()) g.unlock();
                // A periodic task: the monitor gets the lock between the samples.
                std::this_thread::sleep_for(std::chrono::microseconds(50));
            }
            done.store(true);
        });
        long polls = 0;
        double seen = 0.0;
        std::thread monitor([&] {
            while (!done.load()) {
                pmx_supervisor_report r{};
                std::unique_lock<std::mutex> g(lock, std::defer_lock);
                if (locked) g.lock();
                if (sup.status(r) != PMX_OK || r.level > 3) failures.fetch_add(1);
                const double t = rig.time();
                if (t > seen) seen = t;
                ++polls;
            }
        });
        auto queries = [&] {
            for (int i = 0; i < 200; ++i) {
                pmx_supervisor_report r{};
                pmx::State s{};
                if (idle.status(r) != PMX_OK || plant.state(s) != PMX_OK || plant.time() != 0.0 ||
                    idle.last_error().size() > 511) {
                    failures.fetch_add(1);
                }
            }
        };
        std::thread q1(queries), q2(queries);
        stepper.join();
        monitor.join();
        q1.join();
        q2.join();
        if (failures.load() != 0 || seen == 0.0 || polls < 10) {
            std::fprintf(stderr, "threads: %d failed calls, %ld polls, the monitor saw t = %g s\n", failures.load(),
                         polls, seen);
            return 1;
        }
        std::printf("threads: ok, %ld polls\n", polls);
        return 0;
    } catch (const pmx::Error& e) {
        std::fprintf(stderr, "threads: %s\n", e.what());
        return 1;
    }
}
