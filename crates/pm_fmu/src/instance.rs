//! One FMU instance, in safe Rust: its state machine (instantiated, initialisation mode, step mode,
//! terminated), its scenario, its model and inputs and outputs, the step rule, its saved states and their
//! serialisation. The exported `fmi3*` functions (`api`) check their pointers and call these methods.
//!
//! The step rule: a communication step `h` must be a whole multiple `n >= 1` of the scenario's inner
//! sample time Dt (within 1e-6 Dt), from the FMU's own time (within 1e-6 Dt); the step then runs `n`
//! inner samples with the inputs held. Any other step is an error with a message, never a silently
//! different result.
//!
//! A saved state (`fmi3GetFMUState`) is a copy of the whole instance, so that restoring it replays bit
//! for bit. Its serialisation is the scenario, the inputs of every sample so far and the outputs they
//! gave: deserialising builds the model again and replays those inputs (the core is deterministic),
//! then checks that the outputs are the same bits. The inputs are kept in a buffer reserved at the
//! initialisation for the run's length (`stopTime`, else the scenario's `duration`), so that a step
//! allocates nothing; past it a state can still be saved and restored, but not serialised.

use crate::describe::{token, MAGIC, VERSION};
use crate::model::Model;
use crate::variables::{self, Kind, Start, VR_SCENARIO, VR_TIME};
use pm_core::scenario_file::ScenarioFile;
use pm_core::trajectory::Reference;
use std::ffi::{CStr, CString};
use std::fmt::{self, Write};

mod serial;
use serial::{deserialize, serialize};

/// The most inner samples whose inputs are kept for serialisation (4e6: 67 min at 1 kHz).
pub const MAX_LOGGED_SAMPLES: usize = 4_000_000;
/// The largest number of Float64 variables of a kind.
pub const MAX_VARS: usize = 16;
/// The tolerance of the step rule, in inner sample times.
pub const STEP_TOLERANCE: f64 = 1e-6;

/// A message for the logger, formatted without allocating (truncated to fit, NUL-terminated).
pub struct Msg {
    buf: [u8; 1024],
    len: usize,
}

impl Default for Msg {
    fn default() -> Self {
        Msg {
            buf: [0; 1024],
            len: 0,
        }
    }
}

impl Msg {
    /// Empties the message.
    pub fn clear(&mut self) {
        self.len = 0;
        self.buf[0] = 0;
    }

    /// The message as a C string (valid until the next change).
    pub fn as_cstr(&self) -> &CStr {
        CStr::from_bytes_until_nul(&self.buf[..=self.len]).unwrap_or(c"")
    }

    /// The message as text.
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.buf[..self.len]).unwrap_or("")
    }
}

impl Write for Msg {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = self.buf.len() - 1 - self.len;
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        // A NUL inside a message would cut it short in C: replaced by a space.
        for (d, b) in self.buf[self.len..self.len + n]
            .iter_mut()
            .zip(s.as_bytes())
        {
            *d = if *b == 0 { b' ' } else { *b };
        }
        self.len += n;
        self.buf[self.len] = 0;
        Ok(())
    }
}

/// Where the instance is in the FMI 3.0 co-simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// After instantiation (and `fmi3Reset`): the scenario may be set.
    Instantiated,
    /// Between `fmi3EnterInitializationMode` and `fmi3ExitInitializationMode`.
    Initialization,
    /// Stepping.
    Step,
    /// After `fmi3Terminate`.
    Terminated,
}

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated",
            Phase::Initialization => "initialization mode",
            Phase::Step => "step mode",
            Phase::Terminated => "terminated",
        }
    }

    fn code(self) -> u8 {
        match self {
            Phase::Instantiated => 0,
            Phase::Initialization => 1,
            Phase::Step => 2,
            Phase::Terminated => 3,
        }
    }

    fn of_code(c: u8) -> Option<Phase> {
        Some(match c {
            0 => Phase::Instantiated,
            1 => Phase::Initialization,
            2 => Phase::Step,
            3 => Phase::Terminated,
            _ => return None,
        })
    }
}

/// A failed call: its message is in the instance's [`Msg`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Failed;

/// The result of an instance's method.
pub type Res<T = ()> = Result<T, Failed>;

/// What the instance computes with, once the initialisation has started.
#[derive(Debug, Clone)]
pub struct Running {
    /// The model.
    pub model: Model,
    /// The inner sample time, s.
    pub dt: f64,
    /// The FMU's time at sample 0, s (`startTime`).
    pub start_time: f64,
    /// Inner samples done.
    pub k: u64,
    /// The inputs of every sample done (`kind.inputs()` each), up to `reserved` samples.
    pub log: Vec<f64>,
    /// The samples whose inputs `log` has room for (reserved at the initialisation).
    pub reserved: usize,
    /// True once a sample did not fit into `log` (no serialisation then).
    pub log_full: bool,
}

/// The part of an instance that a saved state holds.
#[derive(Debug, Clone)]
pub struct State {
    /// Where in the state machine.
    pub phase: Phase,
    /// True after a failure of the model (only a state restore, a reset or freeing go on).
    pub failed: bool,
    /// The scenario's TOML text (the String parameter `scenario`).
    pub scenario: CString,
    /// The Float64 variables (inputs as set, outputs as computed).
    pub values: [f64; MAX_VARS],
    /// The model, from the initialisation on.
    pub running: Option<Running>,
}

/// A saved state (`fmi3FMUState`).
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// Which FMU it is of.
    pub kind: Kind,
    /// The state.
    pub state: State,
}

/// One FMU instance.
pub struct Instance {
    /// Which FMU.
    pub kind: Kind,
    /// The instance's name (for the logger).
    pub name: CString,
    /// The scenario of the FMU's resources (`fmi3Reset` goes back to it).
    pub resource_scenario: CString,
    /// The state.
    pub state: State,
    /// The message of the last error or event.
    pub msg: Msg,
    /// True when the importer turned debug logging on (events are then logged; errors always are).
    pub logging_on: bool,
}

fn scenario_of(text: &CStr) -> Result<ScenarioFile, String> {
    let text = text
        .to_str()
        .map_err(|_| "scenario: not valid UTF-8".to_string())?;
    ScenarioFile::from_toml(text).map_err(|e| e.to_string())
}

fn reference_of(file: &ScenarioFile) -> Result<Reference, String> {
    Reference::from_moves(file.moves.clone(), file.sim.controller.inner_sample_time)
        .map_err(|e| e.to_string())
}

/// The start values of the kind's inputs for the scenario `file`.
fn start_values(kind: Kind, file: &ScenarioFile) -> Result<[f64; MAX_VARS], String> {
    let reference = reference_of(file)?;
    let s0 = pm_core::cascade::start_state_of(&file.sim.controller.model.axis, &reference);
    let mut v = [0.0; MAX_VARS];
    for (i, var) in kind.variables().iter().enumerate() {
        v[i] = match var.start {
            Start::None | Start::Zero => 0.0,
            Start::StartState(j) => s0[j],
        };
    }
    Ok(v)
}

impl Instance {
    /// A new instance of `kind` for the scenario `scenario` of the FMU's resources, checked against the
    /// instantiation token `given` (the model description's).
    pub fn new(
        kind: Kind,
        name: CString,
        scenario: CString,
        given: &str,
        logging_on: bool,
    ) -> Result<Instance, String> {
        let expected = token(kind, scenario.as_bytes());
        if given != expected {
            return Err(format!(
                "instantiationToken: {given:?} is not this FMU's ({expected:?}: the {} FMU of pm-axis {VERSION} for the scenario in its resources)",
                kind.name()
            ));
        }
        let file = scenario_of(&scenario)?;
        let values = start_values(kind, &file)?;
        Ok(Instance {
            kind,
            name,
            resource_scenario: scenario.clone(),
            state: State {
                phase: Phase::Instantiated,
                failed: false,
                scenario,
                values,
                running: None,
            },
            msg: Msg::default(),
            logging_on,
        })
    }

    /// Writes an error message.
    pub fn fail(&mut self, args: fmt::Arguments<'_>) -> Failed {
        self.msg.clear();
        let _ = self.msg.write_fmt(args);
        Failed
    }

    fn expect_phase(&mut self, what: &str, allowed: &[Phase]) -> Res {
        let p = self.state.phase;
        if allowed.contains(&p) {
            return Ok(());
        }
        Err(self.fail(format_args!(
            "{what}: not allowed in {} (allowed in: {})",
            p.name(),
            PhaseList(allowed)
        )))
    }

    fn expect_sound(&mut self, what: &str) -> Res {
        if self.state.failed {
            return Err(self.fail(format_args!(
                "{what}: the instance failed before (restore a saved state with fmi3SetFMUState, or fmi3Reset)"
            )));
        }
        Ok(())
    }

    /// `fmi3EnterInitializationMode`: builds the model of the scenario; `stop_time` (if defined) sizes
    /// the buffer of inputs kept for serialisation.
    pub fn enter_initialization(&mut self, start_time: f64, stop_time: Option<f64>) -> Res {
        const W: &str = "fmi3EnterInitializationMode";
        self.expect_phase(W, &[Phase::Instantiated])?;
        if !start_time.is_finite() {
            return Err(self.fail(format_args!(
                "{W}: startTime must be finite, got {start_time}"
            )));
        }
        let file = match scenario_of(&self.state.scenario) {
            Ok(f) => f,
            Err(e) => return Err(self.fail(format_args!("{W}: {e}"))),
        };
        let dt = file.sim.controller.inner_sample_time;
        let made = reference_of(&file)
            .and_then(|r| Model::new(self.kind, &file.sim, &r).map_err(|e| e.to_string()));
        let model = match made {
            Ok(m) => m,
            Err(e) => return Err(self.fail(format_args!("{W}: {e}"))),
        };
        let horizon = match stop_time {
            Some(t) if t.is_finite() && t > start_time => t - start_time,
            _ => file.sim.duration,
        }
        .max(file.sim.duration);
        let samples = ((horizon / dt).ceil() as usize + 1).min(MAX_LOGGED_SAMPLES);
        let running = Running {
            model,
            dt,
            start_time,
            k: 0,
            log: Vec::with_capacity(samples * self.kind.inputs()),
            reserved: samples,
            log_full: false,
        };
        self.state.running = Some(running);
        self.refresh_outputs();
        self.state.phase = Phase::Initialization;
        Ok(())
    }

    /// `fmi3ExitInitializationMode`.
    pub fn exit_initialization(&mut self) -> Res {
        self.expect_phase("fmi3ExitInitializationMode", &[Phase::Initialization])?;
        self.state.phase = Phase::Step;
        Ok(())
    }

    /// `fmi3Terminate`.
    pub fn terminate(&mut self) -> Res {
        self.expect_phase(
            "fmi3Terminate",
            &[Phase::Initialization, Phase::Step, Phase::Terminated],
        )?;
        self.state.phase = Phase::Terminated;
        Ok(())
    }

    /// `fmi3Reset`: back to the state after instantiation.
    pub fn reset(&mut self) -> Res {
        let file = match scenario_of(&self.resource_scenario) {
            Ok(f) => f,
            Err(e) => return Err(self.fail(format_args!("fmi3Reset: {e}"))),
        };
        let values = match start_values(self.kind, &file) {
            Ok(v) => v,
            Err(e) => return Err(self.fail(format_args!("fmi3Reset: {e}"))),
        };
        self.state = State {
            phase: Phase::Instantiated,
            failed: false,
            scenario: self.resource_scenario.clone(),
            values,
            running: None,
        };
        Ok(())
    }

    fn refresh_outputs(&mut self) {
        let n_in = self.kind.inputs();
        let n = self.kind.variables().len();
        if let Some(r) = &self.state.running {
            r.model.outputs(&mut self.state.values[n_in..n]);
        }
    }

    /// The FMU's current time, s.
    pub fn time(&self) -> f64 {
        match &self.state.running {
            Some(r) => r.start_time + r.k as f64 * r.dt,
            None => 0.0,
        }
    }

    /// `fmi3GetFloat64` of one value reference.
    pub fn get_float64(&mut self, vr: u32) -> Res<f64> {
        if vr == VR_TIME {
            return Ok(self.time());
        }
        let Some(i) = variables::index_of(self.kind, vr) else {
            return Err(self.fail(format_args!(
                "fmi3GetFloat64: no Float64 variable has value reference {vr} (the {} FMU's value references are 0 to {})",
                self.kind.name(),
                self.kind.variables().len()
            )));
        };
        if i >= self.kind.inputs() && self.state.running.is_none() {
            let name = self.kind.variables()[i].name;
            return Err(self.fail(format_args!(
                "fmi3GetFloat64: the output {name} (value reference {vr}) is computed from fmi3EnterInitializationMode on"
            )));
        }
        Ok(self.state.values[i])
    }

    /// `fmi3SetFloat64` of one value reference.
    pub fn set_float64(&mut self, vr: u32, v: f64) -> Res {
        const W: &str = "fmi3SetFloat64";
        self.expect_phase(
            W,
            &[Phase::Instantiated, Phase::Initialization, Phase::Step],
        )?;
        match variables::index_of(self.kind, vr) {
            Some(i) if i < self.kind.inputs() => {
                self.state.values[i] = v;
                Ok(())
            }
            Some(i) => {
                let name = self.kind.variables()[i].name;
                Err(self.fail(format_args!(
                    "{W}: value reference {vr} is the output {name}, not an input"
                )))
            }
            None if vr == VR_TIME => Err(self.fail(format_args!(
                "{W}: value reference 0 is the independent variable time, not an input"
            ))),
            None => Err(self.fail(format_args!(
                "{W}: no Float64 variable has value reference {vr} (the {} FMU's inputs are 1 to {})",
                self.kind.name(),
                self.kind.inputs()
            ))),
        }
    }

    /// `fmi3GetString` of one value reference (the scenario).
    pub fn get_string(&mut self, vr: u32) -> Res<*const std::ffi::c_char> {
        if vr != VR_SCENARIO {
            return Err(self.fail(format_args!(
                "fmi3GetString: no String variable has value reference {vr} (the scenario's is {VR_SCENARIO})"
            )));
        }
        Ok(self.state.scenario.as_ptr())
    }

    /// `fmi3SetString` of one value reference (the scenario, before the initialisation).
    pub fn set_string(&mut self, vr: u32, text: &CStr) -> Res {
        const W: &str = "fmi3SetString";
        if vr != VR_SCENARIO {
            return Err(self.fail(format_args!(
                "{W}: no String variable has value reference {vr} (the scenario's is {VR_SCENARIO})"
            )));
        }
        if self.state.phase != Phase::Instantiated {
            return Err(self.fail(format_args!(
                "{W}: scenario is a fixed parameter: set it before fmi3EnterInitializationMode (now in {})",
                self.state.phase.name()
            )));
        }
        if let Err(e) = scenario_of(text) {
            return Err(self.fail(format_args!("{W}: {e}")));
        }
        self.state.scenario = text.to_owned();
        Ok(())
    }

    /// `fmi3DoStep` from `t` over `h` (the step rule of the module's documentation). Returns the time
    /// reached; on a failure of the model, the time of the last sample done is in the error's `Err`
    /// branch through [`Instance::time`]. Allocates nothing.
    pub fn do_step(&mut self, t: f64, h: f64) -> Res<f64> {
        const W: &str = "fmi3DoStep";
        self.expect_phase(W, &[Phase::Step])?;
        self.expect_sound(W)?;
        let now = self.time();
        let kind = self.kind;
        let Some(r) = &self.state.running else {
            return Err(self.fail(format_args!("{W}: no model (a bug)")));
        };
        let dt = r.dt;
        let tol = STEP_TOLERANCE * dt;
        if !(t.is_finite() && (t - now).abs() <= tol) {
            return Err(self.fail(format_args!(
                "{W}: currentCommunicationPoint {t} is not the FMU's time {now} s"
            )));
        }
        let n = (h / dt).round();
        if !(h.is_finite() && n >= 1.0 && (h - n * dt).abs() <= tol) {
            return Err(self.fail(format_args!(
                "{W}: communicationStepSize {h} s is not a whole multiple of the inner sample time {dt} s (the step rule: n * {dt} s, n >= 1)"
            )));
        }
        let n_in = kind.inputs();
        let mut u = [0.0; 4];
        u[..n_in].copy_from_slice(&self.state.values[..n_in]);
        let mut failure = None;
        if let Some(r) = &mut self.state.running {
            for _ in 0..n as u64 {
                if let Err(e) = r.model.sample(&u[..n_in]) {
                    failure = Some((e, r.start_time + r.k as f64 * r.dt));
                    break;
                }
                r.k += 1;
                if !r.log_full && r.log.len() + n_in <= r.reserved * n_in {
                    r.log.extend_from_slice(&u[..n_in]);
                } else {
                    r.log_full = true;
                }
            }
        }
        self.refresh_outputs();
        if let Some((e, at)) = failure {
            self.state.failed = true;
            return Err(self.fail(format_args!("{W}: at t = {at} s: {e}")));
        }
        Ok(self.time())
    }

    /// `fmi3GetFMUState`.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            kind: self.kind,
            state: self.state.clone(),
        }
    }

    /// `fmi3SetFMUState`.
    pub fn restore(&mut self, s: &Snapshot) -> Res {
        if s.kind != self.kind {
            return Err(self.fail(format_args!(
                "fmi3SetFMUState: the state is of the {} FMU, this is the {} FMU",
                s.kind.name(),
                self.kind.name()
            )));
        }
        // The log keeps room for its reserved samples (the instance's own buffer if it is large enough),
        // so that the steps after a restore allocate nothing either.
        let log = self
            .state
            .running
            .as_mut()
            .map(|r| std::mem::take(&mut r.log));
        self.state = s.state.clone();
        if let Some(r) = self.state.running.as_mut() {
            let want = r.reserved * self.kind.inputs();
            match log {
                Some(mut old) if old.capacity() >= want => {
                    old.clear();
                    old.extend_from_slice(&r.log);
                    r.log = old;
                }
                _ => r.log.reserve_exact(want.saturating_sub(r.log.len())),
            }
        }
        Ok(())
    }

    /// `fmi3SerializeFMUState` of `s`: the bytes, or the reason it cannot be serialised.
    pub fn serialize(&mut self, s: &Snapshot) -> Res<Vec<u8>> {
        match serialize(s) {
            Ok(b) => Ok(b),
            Err(e) => Err(self.fail(format_args!("fmi3SerializeFMUState: {e}"))),
        }
    }

    /// `fmi3DeserializeFMUState`: the saved state of `bytes` (the model built again and the inputs
    /// replayed).
    pub fn deserialize(&mut self, bytes: &[u8]) -> Res<Snapshot> {
        match deserialize(self.kind, bytes) {
            Ok(s) => Ok(s),
            Err(e) => Err(self.fail(format_args!("fmi3DeserializeFMUState: {e}"))),
        }
    }
}

struct PhaseList<'a>(&'a [Phase]);

impl fmt::Display for PhaseList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            f.write_str(p.name())?;
        }
        Ok(())
    }
}
