//! The recording of one run: the channels of every topic, a sample's messages, the chunks closed every
//! second of log time, the metadata at the start and the end.

use crate::file::RecordError;
use crate::json::{object, Value};
use crate::mcap::McapWriter;
use crate::rows::{self, Extra, Tap};
use crate::topics::{json_schema, TOPICS};
use pm_core::runner::{LoopSample, NmpcSample, SupervisorSample};
use pm_core::simulation::{Sample, SampleSink};
use pm_core::Error;
use std::fs::File;
use std::io::{self, BufWriter};

/// A runner's chunk is closed once its messages span this much log time, ns (or at [`CHUNK_BYTES`]).
pub const CHUNK_SPAN_NS: u64 = 1_000_000_000;
/// A simulation's chunk is closed once it holds this many samples (1 s at 1 kHz; a simulation runs
/// faster than real time, so this is well under a second of its wall time), or at [`CHUNK_BYTES`]: a
/// sparse recording of a long run then makes few chunks, and its summary's chunk index stays small.
pub const CHUNK_SAMPLES: u64 = 1000;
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
    /// What the caller attaches to the run (written as the `pm_axis.user` metadata when not empty).
    pub user: Vec<(String, String)>,
}

/// Writes the samples of a run into an MCAP file.
pub struct Recorder {
    w: McapWriter<BufWriter<File>>,
    /// The same file, for `fsync` after a real-time run's chunk is written.
    file: File,
    ids: Vec<u16>,
    buf: String,
    start_ns: u64,
    error: Option<String>,
    samples: u64,
    in_chunk: u64,
    chunks: u64,
    real_time: bool,
}

fn io_err(e: io::Error) -> RecordError {
    RecordError(format!("record: writing failed: {e}"))
}

impl Recorder {
    /// Starts the recording in `file` (from [`crate::create`]): header, schemas, channels, the run's
    /// metadata.
    pub fn new(file: File, info: &RunInfo) -> Result<Self, RecordError> {
        let library = format!("pm-axis {}", info.version);
        let handle = file
            .try_clone()
            .map_err(|e| RecordError(format!("record: cannot open the file twice: {e}")))?;
        let mut w = McapWriter::new(BufWriter::new(file), &library).map_err(io_err)?;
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
        if !info.user.is_empty() {
            let pairs: Vec<(&str, &str)> = info
                .user
                .iter()
                .map(|(k, v)| (k.as_str(), v.as_str()))
                .collect();
            w.metadata("pm_axis.user", &pairs).map_err(io_err)?;
        }
        // The channels after the metadata: the upstream writer puts them in the first chunk (a chunk
        // that is open when a Metadata record comes is closed first).
        let mut ids = Vec::new();
        for t in TOPICS {
            ids.push(
                w.add_channel(t.name, t.schema, "jsonschema", &json_schema(t))
                    .map_err(io_err)?,
            );
        }
        Ok(Recorder {
            w,
            file: handle,
            ids,
            buf: String::with_capacity(512),
            start_ns: info.start_ns,
            error: None,
            samples: 0,
            in_chunk: 0,
            chunks: 0,
            real_time: false,
        })
    }

    /// A real-time run's chunks (the runner's writer thread): closed every second of log time, which is
    /// then the wall clock's, instead of every [`CHUNK_SAMPLES`], and synced to the disk (`fsync`), not
    /// only handed to the operating system: what a recording of a real rig needs to survive a power cut.
    pub fn real_time(&mut self) {
        self.real_time = true;
    }

    /// Closes the open chunk, if it holds messages (flushed; synced in real time).
    pub fn close_chunk(&mut self) -> io::Result<()> {
        if self.w.open_chunk().1 == 0 {
            return Ok(());
        }
        self.w.close_chunk()?;
        if self.real_time {
            self.file.sync_data()?;
        }
        self.in_chunk = 0;
        self.chunks += 1;
        Ok(())
    }

    /// The chunks closed so far.
    pub fn chunks_closed(&self) -> u64 {
        self.chunks
    }

    /// The samples written so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The samples in the chunks closed so far: those that are in the file (the open chunk's are not,
    /// until it closes).
    pub fn samples_in_file(&self) -> u64 {
        self.samples - self.in_chunk
    }

    /// The first write error (the run stopped at it), if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Writes the messages of one sample of a simulation (with the truth plant's state when `truth`).
    pub fn write(&mut self, s: &Sample<'_>, truth: bool) -> io::Result<()> {
        let d = s.diagnostics;
        let r = s.reference;
        let row = LoopSample {
            k: s.k,
            t: s.t,
            measurement: s.measurement,
            command: s.command,
            level: s.supervisor.map_or(0, |sv| sv.status().level),
            reference: [r.x, r.v, r.a, r.p_mean],
            p_desired: d.p_desired,
            f_hat: [d.f_hat, d.f_hat_observer],
            nmpc: NmpcSample::of_step(d),
            supervisor: s.supervisor.map(|sv| SupervisorSample::of(&sv.status())),
            learning: s.learning,
            ..LoopSample::default()
        };
        let extra = if truth {
            Extra::Truth(s.truth, s.end_stop_hit)
        } else {
            Extra::None
        };
        self.write_row(&row, extra, None)
    }

    /// Writes the messages of one cycle of the runner's loop, its timing included.
    pub fn write_cycle(&mut self, s: &LoopSample) -> io::Result<()> {
        self.write_row(s, Extra::Timing, None)
    }

    /// [`Recorder::write_cycle`], handing each message's topic index, log time and JSON to `tap` as well
    /// (the live view: the very bytes of the file).
    pub fn write_cycle_tap(&mut self, s: &LoopSample, tap: &mut Tap<'_>) -> io::Result<()> {
        self.write_row(s, Extra::Timing, Some(tap))
    }

    fn write_row(
        &mut self,
        s: &LoopSample,
        extra: Extra,
        mut tap: Option<&mut Tap<'_>>,
    ) -> io::Result<()> {
        let (w, ids) = (&mut self.w, &self.ids);
        rows::encode(
            s,
            extra,
            self.start_ns,
            &mut self.buf,
            &mut |topic, log, json| {
                w.message(ids[topic], log, json.as_bytes())?;
                if let Some(t) = tap.as_mut() {
                    t(topic, log, json);
                }
                Ok(())
            },
        )?;
        self.samples += 1;
        self.in_chunk += 1;
        let (span, bytes) = self.w.open_chunk();
        let full = if self.real_time {
            span >= CHUNK_SPAN_NS
        } else {
            self.in_chunk >= CHUNK_SAMPLES
        };
        if full || bytes >= CHUNK_BYTES {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// A clean end: the run's own metrics (a JSON object) as Metadata, then the summary and index.
    pub fn finish(self, metrics_json: &str) -> Result<(), RecordError> {
        self.finish_with(&[("pm_axis.metrics", metrics_json)])
    }

    /// A clean end: each `(name, JSON object)` as a Metadata record (its one key `json`), then the
    /// summary and index.
    pub fn finish_with(mut self, metadata: &[(&str, &str)]) -> Result<(), RecordError> {
        if let Some(e) = self.error.take() {
            return Err(RecordError(e));
        }
        for (name, json) in metadata {
            self.w.metadata(name, &[("json", json)]).map_err(io_err)?;
        }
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
