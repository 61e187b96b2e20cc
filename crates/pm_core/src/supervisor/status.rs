//! What the supervisor reports: the reasons of its events (as codes), the bounded event log and the
//! status snapshot. Everything here is `Copy` or a fixed-size array: reporting allocates nothing.

/// Why the supervisor acted (its code is the discriminant).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Reason {
    /// A faulty channel reads sound again (level 0 when nothing else is active).
    Recovered = 0,
    /// Level 1: the NMPC failed (an error or a non-finite result); flat inputs (47) for that sample.
    NmpcFailure = 1,
    /// Level 1: the pressure loops failed; the feedforward (16) alone for that sample.
    PressureLoopFailure = 2,
    /// Level 2: a non-finite reading.
    NonFinite = 3,
    /// Level 2: a reading far outside what the channel can read.
    OutOfRange = 4,
    /// Level 2: a jump larger than the physics allows in one sample.
    Spike = 5,
    /// Level 2: a reading frozen while the model says it must move.
    Stuck = 6,
    /// Level 3: a measurement fault lasted longer than `hold_time`.
    FaultTimeout = 7,
    /// Level 3: the position came within `stop_margin` of an end stop.
    EndStop = 8,
    /// Level 3: |e_x| exceeded `max_tracking_error`.
    TrackingError = 9,
    /// Level 3: a measured pressure left the limits.
    PressureLimit = 10,
    /// Level 3: a pressure loop stayed at full opening far from its desired pressure for `hold_time`.
    PressureLost = 11,
    /// A step came later than `deadline` after the previous one, or skipped an inner sample.
    Overrun = 12,
    /// Level 3: `max_overruns` overruns in a row.
    Watchdog = 13,
    /// Level 3: no fallback of the cascade gave a finite command.
    ControllerFailure = 14,
    /// Level 3: a step before `reset(measurement)`.
    NotReset = 15,
    /// `reset_fault()` cleared the safe state.
    FaultReset = 16,
    /// Level 3: the loop running the supervisor was stopped (`Runner.stop()`, an IO failure, Ctrl-C).
    Stopped = 17,
}

/// Number of reason codes.
pub const N_REASONS: usize = 18;

impl Reason {
    /// Every reason, by code.
    pub const ALL: [Reason; N_REASONS] = [
        Reason::Recovered,
        Reason::NmpcFailure,
        Reason::PressureLoopFailure,
        Reason::NonFinite,
        Reason::OutOfRange,
        Reason::Spike,
        Reason::Stuck,
        Reason::FaultTimeout,
        Reason::EndStop,
        Reason::TrackingError,
        Reason::PressureLimit,
        Reason::PressureLost,
        Reason::Overrun,
        Reason::Watchdog,
        Reason::ControllerFailure,
        Reason::NotReset,
        Reason::FaultReset,
        Reason::Stopped,
    ];

    /// The code.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The name (snake case).
    pub fn name(self) -> &'static str {
        match self {
            Reason::Recovered => "recovered",
            Reason::NmpcFailure => "nmpc_failure",
            Reason::PressureLoopFailure => "pressure_loop_failure",
            Reason::NonFinite => "non_finite",
            Reason::OutOfRange => "out_of_range",
            Reason::Spike => "spike",
            Reason::Stuck => "stuck",
            Reason::FaultTimeout => "fault_timeout",
            Reason::EndStop => "end_stop",
            Reason::TrackingError => "tracking_error",
            Reason::PressureLimit => "pressure_limit",
            Reason::PressureLost => "pressure_lost",
            Reason::Overrun => "overrun",
            Reason::Watchdog => "watchdog",
            Reason::ControllerFailure => "controller_failure",
            Reason::NotReset => "not_reset",
            Reason::FaultReset => "fault_reset",
            Reason::Stopped => "stopped",
        }
    }
}

/// What the safe state does, by what still works.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum SafeAction {
    /// Sensors sound: the reference frozen, braked to rest on a rest-to-rest profile by the cascade.
    Brake,
    /// Position or velocity sensor lost: the pressure loops hold the rest pressures (47) of the frozen
    /// reference.
    HoldPressures,
    /// Pressure sensors lost or the controller failing: both valves closed.
    CloseValves,
}

impl SafeAction {
    /// Every action, by code (`action as u8`).
    pub const ALL: [SafeAction; 3] = [
        SafeAction::Brake,
        SafeAction::HoldPressures,
        SafeAction::CloseValves,
    ];

    /// The name (snake case).
    pub fn name(self) -> &'static str {
        match self {
            SafeAction::Brake => "brake",
            SafeAction::HoldPressures => "hold_pressures",
            SafeAction::CloseValves => "close_valves",
        }
    }
}

/// One entry of the event log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// The step's time, s.
    pub t: f64,
    /// The level after the event (0..=3).
    pub level: u8,
    /// Why.
    pub reason: Reason,
    /// The measurement channel (0..4: x_S, v_S, p_l, p_r) it concerns, if any.
    pub channel: Option<u8>,
}

/// Capacity of the event log: the newest events are kept.
pub const EVENT_LOG_LEN: usize = 64;

/// A ring buffer of the newest [`EVENT_LOG_LEN`] events.
#[derive(Debug, Clone, Copy)]
pub struct EventLog {
    buf: [Event; EVENT_LOG_LEN],
    head: usize,
    len: usize,
    total: u64,
}

impl Default for EventLog {
    fn default() -> Self {
        EventLog {
            buf: [Event {
                t: 0.0,
                level: 0,
                reason: Reason::Recovered,
                channel: None,
            }; EVENT_LOG_LEN],
            head: 0,
            len: 0,
            total: 0,
        }
    }
}

impl EventLog {
    /// Appends an event (the oldest is dropped when full).
    pub fn push(&mut self, e: Event) {
        self.buf[self.head] = e;
        self.head = (self.head + 1) % EVENT_LOG_LEN;
        self.len = (self.len + 1).min(EVENT_LOG_LEN);
        self.total += 1;
    }

    /// The newest event.
    pub fn last(&self) -> Option<Event> {
        (self.len > 0).then(|| self.buf[(self.head + EVENT_LOG_LEN - 1) % EVENT_LOG_LEN])
    }

    /// The kept events, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = Event> + '_ {
        let start = (self.head + EVENT_LOG_LEN - self.len) % EVENT_LOG_LEN;
        (0..self.len).map(move |i| self.buf[(start + i) % EVENT_LOG_LEN])
    }

    /// Events logged since the last reset (kept or dropped).
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Empties the log.
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// A snapshot of the supervisor (`Copy`, no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status {
    /// The level of the last step: 0 normal, 1 fallback, 2 measurement fault, 3 safe state.
    pub level: u8,
    /// The highest level since the last reset.
    pub level_max: u8,
    /// True while the safe state is latched.
    pub safe: bool,
    /// The safe action, while latched.
    pub action: Option<SafeAction>,
    /// The reason the safe state was entered, while latched.
    pub safe_reason: Option<Reason>,
    /// The active fault of each measurement channel (x_S, v_S, p_l, p_r).
    pub active: [Option<Reason>; 4],
    /// How often each reason occurred since the last reset (index: the code).
    pub counts: [u64; N_REASONS],
    /// The newest event.
    pub last_event: Option<Event>,
    /// Overruns since the last reset, and in a row now.
    pub overruns: u64,
    /// Overruns in a row.
    pub overruns_in_a_row: u32,
    /// Inner samples the cascade skipped (not replayed).
    pub skipped_samples: u64,
}
