//! pm_record: recordings of pm-axis runs in MCAP (docs/recording.md), written beside the simulation and
//! the runner, never inside the controller (the cascade, the NMPC and the supervisor do no IO).
//!
//! [`Recorder`] writes one sample at a time: JSON messages on the topics of [`topics::TOPICS`] with
//! `jsonschema` schemas (Foxglove and PlotJuggler plot them without configuration), zstd chunks closed at
//! least every second of log time and flushed, the run's scenario, version and start time as Metadata at
//! the start, the run's own metrics as Metadata at a clean end, then the summary and index.

mod file;
pub mod json;
pub mod live;
pub mod mcap;
pub mod reader;
mod recorder;
mod ring_writer;
mod rows;
mod runner_recording;
pub mod session;
pub mod topics;

pub use file::{check, create, RecordError};
pub use recorder::{metrics_json, Recorder, RunInfo, CHUNK_SAMPLES, CHUNK_SPAN_NS};
pub use ring_writer::RingWriter;
pub use runner_recording::{Counters, RunnerRecording, RING_CAPACITY};
