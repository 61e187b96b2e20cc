//! The messages of one sample: a JSON object per topic of [`TOPICS`] (the fields in the topic's order),
//! written by the recorder into the file and by the live view onto its WebSocket, the same bytes.

use crate::json::{object, Value};
use crate::topics::{
    COMMAND, CONTROLLER, LEARNING, MEASUREMENT, NMPC, REFERENCE, SUPERVISOR, TIMING, TOPICS, TRUTH,
};
use pm_core::runner::LoopSample;
use std::io;

/// What a row has besides the controller's topics.
#[derive(Clone, Copy)]
pub(crate) enum Extra {
    None,
    /// A simulation's truth plant state and end-stop flag.
    Truth([f64; 6], bool),
    /// A runner cycle's timing.
    Timing,
}

/// A second reader of a row's messages (the live view): topic index, log time (ns), the JSON object.
pub(crate) type Tap<'a> = dyn FnMut(usize, u64, &str) + 'a;

/// The sink of a row's messages: topic index, log time (ns), the JSON object.
pub(crate) type Emit<'a> = dyn FnMut(usize, u64, &str) -> io::Result<()> + 'a;

/// Encodes the messages of `s` (log time `start_ns` + its time) into `buf`, one topic after the other,
/// handing each to `emit`.
pub(crate) fn encode(
    s: &LoopSample,
    extra: Extra,
    start_ns: u64,
    buf: &mut String,
    emit: &mut Emit<'_>,
) -> io::Result<()> {
    let mut put = |topic: usize, log: u64, values: &[Value<'_>]| {
        object(buf, TOPICS[topic].fields.iter().map(|f| f.name), values);
        emit(topic, log, buf)
    };
    use Value::{Bool, Int, Num, Text};
    let log = start_ns + (s.t * 1e9).round().max(0.0) as u64;
    let (m, c, r) = (s.measurement, s.command, s.reference);
    let t = Num(s.t);
    put(
        MEASUREMENT,
        log,
        &[t, Int(s.k), Num(m[0]), Num(m[1]), Num(m[2]), Num(m[3])],
    )?;
    put(COMMAND, log, &[t, Num(c[0]), Num(c[1])])?;
    put(
        REFERENCE,
        log,
        &[t, Num(r[0]), Num(r[1]), Num(r[2]), Num(r[3])],
    )?;
    let (p, f) = (s.p_desired, s.f_hat);
    put(
        CONTROLLER,
        log,
        &[t, Num(p[0]), Num(p[1]), Num(f[0]), Num(f[1])],
    )?;
    if let Some(i) = s.nmpc {
        put(
            NMPC,
            log,
            &[
                t,
                Num(i.error_norm_before),
                Num(i.error_norm_after),
                Int(i.iterations),
                Num(i.u_apply[0]),
                Num(i.u_apply[1]),
                Num(i.step_width),
                Num(i.mu),
            ],
        )?;
    }
    if let Some(sv) = s.supervisor {
        put(
            SUPERVISOR,
            log,
            &[
                t,
                Int(u64::from(s.level)),
                Bool(sv.safe),
                Text(sv.reason.map(|r| r.name())),
                Text(sv.action.map(|a| a.name())),
            ],
        )?;
    }
    if let Some(l) = s.learning {
        put(
            LEARNING,
            log,
            &[
                t,
                Text(l.in_use.map(|u| u.name())),
                Text(l.state.map(|u| u.name())),
                Text(l.reason.map(|r| r.name())),
                Int(u64::from(l.reverts)),
                Num(l.pressure_offset),
            ],
        )?;
    }
    match extra {
        Extra::Truth(x, hit) => put(
            TRUTH,
            log,
            &[
                t,
                Num(x[0]),
                Num(x[1]),
                Num(x[2]),
                Num(x[3]),
                Num(x[4]),
                Num(x[5]),
                Bool(hit),
            ],
        )?,
        Extra::Timing => {
            let us = |ns: u64| Num(ns as f64 * 1e-3);
            let [rd, cp, wr] = s.times_ns;
            put(
                TIMING,
                log,
                &[t, us(rd), us(cp), us(wr), Num(s.lateness * 1e6)],
            )?;
        }
        Extra::None => {}
    }
    Ok(())
}
