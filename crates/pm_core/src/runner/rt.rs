//! The operating-system side of the real-time loop: the monotonic clock, absolute-deadline sleeps and
//! `SCHED_FIFO`. The one module of pm_core that calls the C library (through `libc`); every call is a
//! plain system call on values owned by the caller, with the SAFETY argument beside it. Off Linux the
//! clock and the sleep fall back to `std` and `SCHED_FIFO` is reported as unavailable.
#![allow(unsafe_code)]

/// Nanoseconds on the monotonic clock (`CLOCK_MONOTONIC`): never jumps, shared by every thread.
#[cfg(target_os = "linux")]
#[inline]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, exclusively borrowed timespec; CLOCK_MONOTONIC always exists on Linux,
    // so the call cannot fail and only writes `ts`.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until the monotonic clock reads `deadline_ns` (an absolute deadline: no drift from the time
/// spent computing the sleep). Interrupted sleeps resume.
#[cfg(target_os = "linux")]
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec that outlives the call; with TIMER_ABSTIME the remainder
        // pointer is unused and may be null.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Puts the calling thread under `SCHED_FIFO` at `priority` (1..=99). Returns the OS error number when
/// the process may not (no root, no `CAP_SYS_NICE`, no `RLIMIT_RTPRIO`).
#[cfg(target_os = "linux")]
pub fn set_fifo(priority: i32) -> std::result::Result<(), i32> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is a valid sched_param that outlives the call; pthread_self() is the calling
    // thread, which is alive for the whole call.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(rc)
    }
}

#[cfg(not(target_os = "linux"))]
fn epoch() -> std::time::Instant {
    use std::sync::OnceLock;
    static EPOCH: OnceLock<std::time::Instant> = OnceLock::new();
    *EPOCH.get_or_init(std::time::Instant::now)
}

/// Nanoseconds on the monotonic clock (`std::time::Instant` off Linux).
#[cfg(not(target_os = "linux"))]
#[inline]
pub fn now_ns() -> u64 {
    epoch().elapsed().as_nanos() as u64
}

/// Sleeps until `deadline_ns` (relative `std` sleep off Linux).
#[cfg(not(target_os = "linux"))]
pub fn sleep_until(deadline_ns: u64) {
    let now = now_ns();
    if deadline_ns > now {
        std::thread::sleep(std::time::Duration::from_nanos(deadline_ns - now));
    }
}

/// `SCHED_FIFO` is not available off Linux (ENOSYS).
#[cfg(not(target_os = "linux"))]
pub fn set_fifo(_priority: i32) -> std::result::Result<(), i32> {
    Err(38)
}

/// Spins on the clock until `deadline_ns` (the final part of a wait: no scheduler wake-up latency).
#[inline]
pub fn spin_until(deadline_ns: u64) {
    while now_ns() < deadline_ns {
        std::hint::spin_loop();
    }
}

/// The text of an OS error number from [`set_fifo`].
pub fn errno_text(e: i32) -> &'static str {
    match e {
        1 => "EPERM: the process may not use real-time scheduling (needs root, CAP_SYS_NICE or RLIMIT_RTPRIO)",
        22 => "EINVAL: invalid priority",
        38 => "ENOSYS: real-time scheduling is not available on this system",
        _ => "the system refused real-time scheduling",
    }
}
