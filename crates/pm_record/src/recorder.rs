//! The recording of one run: the channels of every topic, a sample's messages, the chunks closed every
//! second of log time, the metadata at the start and the end.

use crate::file::RecordError;
use crate::json::{object, Value};
use crate::mcap::McapWriter;
use crate::topics::{
    json_schema, COMMAND, CONTROLLER, MEASUREMENT, NMPC, REFERENCE, SUPERVISOR, TOPICS, TRUTH,
};
use pm_core::simulation::{Sample, SampleSink};
use pm_core::Error;
use std::fs::File;
use std::io::{self, BufWriter};

/// A chunk is closed once its messages span this much log time, ns (or at [`CHUNK_BYTES`]).
pub const CHUNK_SPAN_NS: u64 = 1_000_000_000;
/// A chunk is closed once it holds this many uncompressed bytes.
const CHUNK_BYTES: usize = 4 << 20;

/// What is written once per file, at the start.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// The fully resolved scenario (TOML text).
    pub scenario: String,
    /// The pm-axis version.
    pub version: String,
    /// The start time, ns since the Unix epoch (log times count from it).
    pub start_ns: u64,
    /// The inner sample time Dt, s.
    pub inner_sample_time: f64,
    /// NMPC samples per inner sample period (t_s / Dt).
    pub nmpc_ratio: u64,
    /// "simulate" or "runner".
    pub source: String,
}

/// Writes the samples of a run into an MCAP file.
pub struct Recorder {
    w: McapWriter<BufWriter<File>>,
    ids: Vec<u16>,
    buf: String,
    start_ns: u64,
    error: Option<String>,
    samples: u64,
}

fn io_err(e: io::Error) -> RecordError {
    RecordError(format!("record: writing failed: {e}"))
}

impl Recorder {
    /// Starts the recording in `file` (from [`crate::create`]): header, schemas, channels, the run's
    /// metadata.
    pub fn new(file: File, info: &RunInfo) -> Result<Self, RecordError> {
        let library = format!("pm-axis {}", info.version);
        let mut w = McapWriter::new(BufWriter::new(file), &library).map_err(io_err)?;
        let mut ids = Vec::new();
        for t in TOPICS {
            ids.push(
                w.add_channel(t.name, t.schema, "jsonschema", &json_schema(t))
                    .map_err(io_err)?,
            );
        }
        let (dt, ratio, start) = (
            format!("{:?}", info.inner_sample_time),
            info.nmpc_ratio.to_string(),
            info.start_ns.to_string(),
        );
        w.metadata(
            "pm_axis.run",
            &[
                ("scenario", &info.scenario),
                ("version", &info.version),
                ("start_time_ns", &start),
                ("inner_sample_time", &dt),
                ("nmpc_ratio", &ratio),
                ("source", &info.source),
            ],
        )
        .map_err(io_err)?;
        Ok(Recorder {
            w,
            ids,
            buf: String::with_capacity(512),
            start_ns: info.start_ns,
            error: None,
            samples: 0,
        })
    }

    /// The samples written so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The first write error (the run stopped at it), if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    fn put(&mut self, topic: usize, log: u64, values: &[Value<'_>]) -> io::Result<()> {
        object(
            &mut self.buf,
            TOPICS[topic].fields.iter().map(|f| f.name),
            values,
        );
        self.w.message(self.ids[topic], log, self.buf.as_bytes())
    }

    /// Writes the messages of one sample; `truth` only in simulation.
    pub fn write(&mut self, s: &Sample<'_>, truth: bool) -> io::Result<()> {
        use Value::{Bool, Int, Num, Text};
        let log = self.start_ns + (s.t * 1e9).round().max(0.0) as u64;
        let (m, c, r, d) = (s.measurement, s.command, s.reference, s.diagnostics);
        let t = Num(s.t);
        self.put(
            MEASUREMENT,
            log,
            &[t, Int(s.k), Num(m[0]), Num(m[1]), Num(m[2]), Num(m[3])],
        )?;
        self.put(COMMAND, log, &[t, Num(c[0]), Num(c[1])])?;
        self.put(
            REFERENCE,
            log,
            &[t, Num(r.x), Num(r.v), Num(r.a), Num(r.p_mean)],
        )?;
        self.put(
            CONTROLLER,
            log,
            &[
                t,
                Num(d.p_desired[0]),
                Num(d.p_desired[1]),
                Num(d.f_hat),
                Num(d.f_hat_observer),
            ],
        )?;
        if let (true, Some(i)) = (d.nmpc_ran, d.nmpc) {
            self.put(
                NMPC,
                log,
                &[
                    t,
                    Num(i.error_norm_before),
                    Num(i.error_norm_after),
                    Int(i.iterations as u64),
                    Num(i.u_apply[0]),
                    Num(i.u_apply[1]),
                    Num(i.step_width),
                    Num(i.mu),
                ],
            )?;
        }
        if let Some(sv) = s.supervisor {
            let st = sv.status();
            self.put(
                SUPERVISOR,
                log,
                &[
                    t,
                    Int(u64::from(st.level)),
                    Bool(st.safe),
                    Text(st.safe_reason.map(|r| r.name())),
                    Text(st.action.map(|a| a.name())),
                ],
            )?;
        }
        if truth {
            let x = s.truth;
            self.put(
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
                    Bool(s.end_stop_hit),
                ],
            )?;
        }
        self.samples += 1;
        let (span, bytes) = self.w.open_chunk();
        if span >= CHUNK_SPAN_NS || bytes >= CHUNK_BYTES {
            self.w.close_chunk()?;
        }
        Ok(())
    }

    /// A clean end: the run's own metrics (a JSON object) as Metadata, then the summary and index.
    pub fn finish(mut self, metrics_json: &str) -> Result<(), RecordError> {
        if let Some(e) = self.error.take() {
            return Err(RecordError(e));
        }
        self.w
            .metadata("pm_axis.metrics", &[("json", metrics_json)])
            .map_err(io_err)?;
        self.w.finish().map_err(io_err)?;
        Ok(())
    }
}

impl SampleSink for Recorder {
    fn sample(&mut self, s: &Sample<'_>) -> pm_core::Result<()> {
        self.write(s, true).map_err(|e| {
            self.error = Some(format!("record: writing failed: {e}"));
            Error::invalid("record", "could not be written", f64::NAN)
        })
    }
}

/// The metrics of a run as the JSON object stored at a clean end (the names of `pm_axis.METRICS`).
pub fn metrics_json(m: &pm_core::metrics::Metrics) -> String {
    use Value::{Bool, Int, Num};
    let mut s = String::new();
    object(
        &mut s,
        [
            "max_abs_ex_mm",
            "rms_ex_mm",
            "max_abs_ep_bar",
            "ss_abs_ex_mm",
            "ss_abs_ep_bar",
            "end_stop_hit",
            "supervisor_level_max",
            "safe_state_entered",
        ]
        .into_iter(),
        &[
            Num(m.max_abs_ex_mm),
            Num(m.rms_ex_mm),
            Num(m.max_abs_ep_bar),
            Num(m.ss_abs_ex_mm),
            Num(m.ss_abs_ep_bar),
            Bool(m.end_stop_hit),
            Int(u64::from(m.supervisor_level_max)),
            Bool(m.safe_state_entered),
        ],
    );
    s
}
