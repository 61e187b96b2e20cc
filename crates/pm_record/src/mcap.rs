//! The MCAP writer of a recording, over the format maintainers' own `mcap` crate (docs/recording.md):
//! the Schemas and Channels, Metadata records, Messages in zstd-compressed Chunks each followed by its
//! MessageIndex records, then DataEnd, the summary (Schemas, Channels, Statistics, ChunkIndexes,
//! MetadataIndexes), the SummaryOffsets, the Footer and the magic. Every chunk carries the CRC-32 of its
//! records, DataEnd that of the data section and the Footer that of the summary. This module decides
//! when a chunk closes (the caller asks, [`McapWriter::close_chunk`]: the crate's size-based closing is
//! off), flushes each closed chunk to the file, so that a killed writer leaves a file readable up to its
//! last chunk, and keeps the compression on this thread (the crate's zstd worker threads are off: they
//! would compete with the real-time loop for the cores).

use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;
use mcap::{Compression, McapError, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::io::{self, Write};

/// The MCAP magic, at the start and the end of a file.
pub const MAGIC: &[u8] = mcap::MAGIC;

/// The zstd level: 1, the fastest (a second of a 1 kHz run compresses in a few ms).
const ZSTD_LEVEL: u32 = 1;

fn io_err(e: McapError) -> io::Error {
    match e {
        McapError::Io(e) => e,
        other => io::Error::other(other.to_string()),
    }
}

/// Writes an MCAP file to `W` as messages arrive; [`McapWriter::finish`] writes the summary. Each chunk
/// is built in memory and written whole when it closes (the crate's no-seek mode), so that the file only
/// ever holds whole chunks; a writer dropped without `finish` leaves the file without its summary (cut
/// short, as a killed one), not a summary that would pass it for a clean end.
pub struct McapWriter<W: Write> {
    /// None once finished (or dropped).
    w: Option<Writer<NoSeek<W>>>,
    /// The log times of the open chunk's first and last messages.
    chunk_times: Option<(u64, u64)>,
    /// The bytes of the open chunk's messages (their payloads and record headers).
    chunk_bytes: usize,
    sequence: u32,
}

/// The bytes of a Message record besides its payload.
const MESSAGE_OVERHEAD: usize = 9 + 2 + 4 + 8 + 8;

impl<W: Write> McapWriter<W> {
    /// Starts a file on `out`: magic and Header (`profile` empty, `library` named).
    pub fn new(out: W, library: &str) -> io::Result<Self> {
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(0)
            .chunk_size(None)
            .disable_seeking(true)
            .library(library)
            .calculate_chunk_crcs(true)
            .calculate_data_section_crc(true)
            .calculate_summary_section_crc(true);
        Ok(McapWriter {
            w: Some(options.create(NoSeek::new(out)).map_err(io_err)?),
            chunk_times: None,
            chunk_bytes: 0,
            sequence: 0,
        })
    }

    /// Adds a schema (`encoding` e.g. `jsonschema`) and a channel of `topic` using it (JSON messages);
    /// returns the channel id. Call before the first message.
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        encoding: &str,
        schema: &str,
    ) -> io::Result<u16> {
        let w = self.writer()?;
        let schema = w
            .add_schema(schema_name, encoding, schema.as_bytes())
            .map_err(io_err)?;
        w.add_channel(schema, topic, "json", &BTreeMap::new())
            .map_err(io_err)
    }

    /// Writes a Metadata record `name` with `pairs`, outside any chunk.
    pub fn metadata(&mut self, name: &str, pairs: &[(&str, &str)]) -> io::Result<()> {
        let metadata = pairs
            .iter()
            .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
            .collect();
        let record = Metadata {
            name: name.to_owned(),
            metadata,
        };
        self.writer()?.write_metadata(&record).map_err(io_err)
    }

    /// Adds a message on channel `id` at `log_time` (ns) to the open chunk.
    pub fn message(&mut self, id: u16, log_time: u64, data: &[u8]) -> io::Result<()> {
        let header = MessageHeader {
            channel_id: id,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer()?
            .write_to_known_channel(&header, data)
            .map_err(io_err)?;
        self.sequence = self.sequence.wrapping_add(1);
        let (first, _) = self.chunk_times.unwrap_or((log_time, log_time));
        self.chunk_times = Some((first, log_time));
        self.chunk_bytes += data.len() + MESSAGE_OVERHEAD;
        Ok(())
    }

    /// The open chunk's log-time span (ns) and its messages' bytes (0 when it holds none).
    pub fn open_chunk(&self) -> (u64, usize) {
        let span = self.chunk_times.map_or(0, |(a, b)| b.saturating_sub(a));
        (span, self.chunk_bytes)
    }

    /// Compresses and writes the open chunk and its message index, then flushes `W` (the recorder then
    /// syncs a real-time recording's file).
    pub fn close_chunk(&mut self) -> io::Result<()> {
        self.writer()?.flush().map_err(io_err)?;
        self.chunk_times = None;
        self.chunk_bytes = 0;
        Ok(())
    }

    /// Closes the open chunk and writes DataEnd, the summary, its offsets, the Footer and the magic;
    /// returns the output.
    pub fn finish(mut self) -> io::Result<W> {
        let mut w = self.w.take().ok_or_else(finished)?;
        let done = w.finish().map_err(io_err);
        let out = w.into_inner().into_inner();
        done.map(|_| out)
    }

    fn writer(&mut self) -> io::Result<&mut Writer<NoSeek<W>>> {
        self.w.as_mut().ok_or_else(finished)
    }
}

fn finished() -> io::Error {
    io::Error::other("the recording is finished")
}

impl<W: Write> Drop for McapWriter<W> {
    fn drop(&mut self) {
        // Without the summary: `Writer`'s own drop would finish the file.
        if let Some(w) = self.w.take() {
            drop(w.into_inner());
        }
    }
}
