//! A minimal MCAP writer (format version 0, docs/recording.md): magic, Header, the Schemas and Channels
//! at the start of the data section, Metadata records, Messages in zstd-compressed Chunks each followed by
//! its MessageIndex records, then DataEnd, the summary (Schemas, Channels, Statistics, ChunkIndexes,
//! MetadataIndexes), the SummaryOffsets, the Footer and the magic again. Each closed chunk is flushed to
//! the file, so a killed writer leaves a file readable up to its last chunk. Every chunk carries the
//! CRC-32 of its records, DataEnd the CRC-32 of the data section (the file from its magic up to DataEnd)
//! and the Footer that of the summary (from its start through the Footer's offsets), as the MCAP
//! specification defines them.

use crate::crc32::{crc32, Crc32};
use std::collections::BTreeMap;
use std::io::{self, Write};

/// The MCAP magic, at the start and the end of a file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

const OP_HEADER: u8 = 0x01;
const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_MESSAGE_INDEX: u8 = 0x07;
const OP_CHUNK_INDEX: u8 = 0x08;
const OP_STATISTICS: u8 = 0x0B;
const OP_METADATA: u8 = 0x0C;
const OP_METADATA_INDEX: u8 = 0x0D;
const OP_SUMMARY_OFFSET: u8 = 0x0E;
const OP_DATA_END: u8 = 0x0F;

/// The chunks' compression: zstd, which every MCAP reader supports.
const COMPRESSION: &str = "zstd";
/// Its level: 1, the fastest (a second of a 1 kHz run compresses in a few ms).
const ZSTD_LEVEL: i32 = 1;

/// Appends a u32-length-prefixed string.
fn put_str(b: &mut Vec<u8>, s: &str) {
    b.extend_from_slice(&(s.len() as u32).to_le_bytes());
    b.extend_from_slice(s.as_bytes());
}

/// Appends a record: opcode, u64 length, content.
fn put_record(b: &mut Vec<u8>, op: u8, content: &[u8]) {
    b.push(op);
    b.extend_from_slice(&(content.len() as u64).to_le_bytes());
    b.extend_from_slice(content);
}

/// Appends a `Map<string, string>` (u32 byte length, then the pairs).
fn put_map(b: &mut Vec<u8>, pairs: &[(&str, &str)]) {
    let mut m = Vec::new();
    for (k, v) in pairs {
        put_str(&mut m, k);
        put_str(&mut m, v);
    }
    b.extend_from_slice(&(m.len() as u32).to_le_bytes());
    b.extend_from_slice(&m);
}

/// The index entry of one closed chunk.
struct ChunkIndex {
    start: u64,
    end: u64,
    offset: u64,
    length: u64,
    message_index_offsets: Vec<(u16, u64)>,
    message_index_length: u64,
    compressed: u64,
    uncompressed: u64,
}

/// Writes an MCAP file to `W` as messages arrive; [`McapWriter::finish`] writes the summary.
pub struct McapWriter<W: Write> {
    out: W,
    pos: u64,
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    chunk: Vec<u8>,
    chunk_times: Option<(u64, u64)>,
    index: BTreeMap<u16, Vec<(u64, u64)>>,
    chunks: Vec<ChunkIndex>,
    metadata: Vec<(u64, u64, String)>,
    counts: BTreeMap<u16, u64>,
    times: Option<(u64, u64)>,
    sequence: u32,
    /// The CRC-32 of everything written so far (the data section until DataEnd).
    data_crc: Crc32,
}

impl<W: Write> McapWriter<W> {
    /// Starts a file on `out`: magic and Header (`profile` empty, `library` named).
    pub fn new(mut out: W, library: &str) -> io::Result<Self> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
        let mut h = Vec::new();
        put_str(&mut h, "");
        put_str(&mut h, library);
        put_record(&mut b, OP_HEADER, &h);
        out.write_all(&b)?;
        let mut data_crc = Crc32::new();
        data_crc.update(&b);
        Ok(McapWriter {
            out,
            pos: b.len() as u64,
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk: Vec::new(),
            chunk_times: None,
            index: BTreeMap::new(),
            chunks: Vec::new(),
            metadata: Vec::new(),
            counts: BTreeMap::new(),
            times: None,
            sequence: 0,
            data_crc,
        })
    }

    fn emit(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.out.write_all(bytes)?;
        self.pos += bytes.len() as u64;
        self.data_crc.update(bytes);
        Ok(())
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
        let id = self.channels.len() as u16 + 1;
        let mut s = Vec::new();
        s.extend_from_slice(&id.to_le_bytes());
        put_str(&mut s, schema_name);
        put_str(&mut s, encoding);
        put_str(&mut s, schema);
        let mut c = Vec::new();
        c.extend_from_slice(&id.to_le_bytes());
        c.extend_from_slice(&id.to_le_bytes());
        put_str(&mut c, topic);
        put_str(&mut c, "json");
        put_map(&mut c, &[]);
        let mut b = Vec::new();
        put_record(&mut b, OP_SCHEMA, &s);
        put_record(&mut b, OP_CHANNEL, &c);
        self.emit(&b)?;
        self.schemas.push(s);
        self.channels.push(c);
        Ok(id)
    }

    /// Writes a Metadata record `name` with `pairs` (outside the chunks; indexed in the summary).
    pub fn metadata(&mut self, name: &str, pairs: &[(&str, &str)]) -> io::Result<()> {
        self.close_chunk()?;
        let mut m = Vec::new();
        put_str(&mut m, name);
        put_map(&mut m, pairs);
        let mut b = Vec::new();
        put_record(&mut b, OP_METADATA, &m);
        let offset = self.pos;
        self.emit(&b)?;
        self.metadata
            .push((offset, b.len() as u64, name.to_string()));
        self.out.flush()
    }

    /// Adds a message of channel `id` at `log_time` ns to the open chunk.
    pub fn message(&mut self, id: u16, log_time: u64, data: &[u8]) -> io::Result<()> {
        let offset = self.chunk.len() as u64;
        self.chunk.push(OP_MESSAGE);
        self.chunk
            .extend_from_slice(&(22 + data.len() as u64).to_le_bytes());
        self.chunk.extend_from_slice(&id.to_le_bytes());
        self.chunk.extend_from_slice(&self.sequence.to_le_bytes());
        self.chunk.extend_from_slice(&log_time.to_le_bytes());
        self.chunk.extend_from_slice(&log_time.to_le_bytes());
        self.chunk.extend_from_slice(data);
        self.sequence = self.sequence.wrapping_add(1);
        self.index.entry(id).or_default().push((log_time, offset));
        *self.counts.entry(id).or_default() += 1;
        let widen = |t: Option<(u64, u64)>| {
            Some(t.map_or((log_time, log_time), |(a, b)| {
                (a.min(log_time), b.max(log_time))
            }))
        };
        self.chunk_times = widen(self.chunk_times);
        self.times = widen(self.times);
        Ok(())
    }

    /// The output.
    pub fn get_ref(&self) -> &W {
        &self.out
    }

    /// The open chunk's span of log times, ns, and its uncompressed size, bytes.
    pub fn open_chunk(&self) -> (u64, usize) {
        let span = self.chunk_times.map_or(0, |(a, b)| b - a);
        (span, self.chunk.len())
    }

    /// Compresses and writes the open chunk and its message indexes, then flushes the file.
    pub fn close_chunk(&mut self) -> io::Result<()> {
        let Some((start, end)) = self.chunk_times.take() else {
            return Ok(());
        };
        let compressed = zstd::bulk::compress(&self.chunk, ZSTD_LEVEL)?;
        let mut c = Vec::with_capacity(compressed.len() + 64);
        c.extend_from_slice(&start.to_le_bytes());
        c.extend_from_slice(&end.to_le_bytes());
        c.extend_from_slice(&(self.chunk.len() as u64).to_le_bytes());
        c.extend_from_slice(&crc32(&self.chunk).to_le_bytes());
        put_str(&mut c, COMPRESSION);
        c.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
        c.extend_from_slice(&compressed);
        let mut b = Vec::with_capacity(c.len() + 9);
        put_record(&mut b, OP_CHUNK, &c);
        let offset = self.pos;
        let length = b.len() as u64;
        let mut offsets = Vec::new();
        let mut at = offset + length;
        for (id, entries) in std::mem::take(&mut self.index) {
            let mut m = Vec::with_capacity(6 + 16 * entries.len());
            m.extend_from_slice(&id.to_le_bytes());
            m.extend_from_slice(&((16 * entries.len()) as u32).to_le_bytes());
            for (t, o) in entries {
                m.extend_from_slice(&t.to_le_bytes());
                m.extend_from_slice(&o.to_le_bytes());
            }
            let before = b.len();
            put_record(&mut b, OP_MESSAGE_INDEX, &m);
            offsets.push((id, at));
            at += (b.len() - before) as u64;
        }
        self.chunks.push(ChunkIndex {
            start,
            end,
            offset,
            length,
            message_index_offsets: offsets,
            message_index_length: b.len() as u64 - length,
            compressed: compressed.len() as u64,
            uncompressed: self.chunk.len() as u64,
        });
        self.chunk.clear();
        self.emit(&b)?;
        self.out.flush()
    }

    /// Closes the open chunk and writes DataEnd, the summary, the summary offsets and the footer; returns
    /// the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.close_chunk()?;
        let mut b = Vec::new();
        put_record(&mut b, OP_DATA_END, &self.data_crc.value().to_le_bytes());
        self.emit(&b)?;
        let summary_start = self.pos;
        let mut s = Vec::new();
        let mut groups = Vec::new();
        let mut group = |s: &mut Vec<u8>, op: u8, records: &mut dyn Iterator<Item = Vec<u8>>| {
            let start = s.len();
            for r in records {
                put_record(s, op, &r);
            }
            if s.len() > start {
                groups.push((op, summary_start + start as u64, (s.len() - start) as u64));
            }
        };
        group(&mut s, OP_SCHEMA, &mut self.schemas.iter().cloned());
        group(&mut s, OP_CHANNEL, &mut self.channels.iter().cloned());
        group(
            &mut s,
            OP_STATISTICS,
            &mut std::iter::once(self.statistics()),
        );
        let chunk_records: Vec<Vec<u8>> = self.chunks.iter().map(chunk_index).collect();
        group(&mut s, OP_CHUNK_INDEX, &mut chunk_records.into_iter());
        let meta: Vec<Vec<u8>> = self
            .metadata
            .iter()
            .map(|(o, l, n)| {
                let mut m = Vec::new();
                m.extend_from_slice(&o.to_le_bytes());
                m.extend_from_slice(&l.to_le_bytes());
                put_str(&mut m, n);
                m
            })
            .collect();
        group(&mut s, OP_METADATA_INDEX, &mut meta.into_iter());
        let offsets_start = summary_start + s.len() as u64;
        for (op, start, len) in groups {
            let mut o = vec![op];
            o.extend_from_slice(&start.to_le_bytes());
            o.extend_from_slice(&len.to_le_bytes());
            put_record(&mut s, OP_SUMMARY_OFFSET, &o);
        }
        let mut f = Vec::new();
        f.extend_from_slice(&summary_start.to_le_bytes());
        f.extend_from_slice(&offsets_start.to_le_bytes());
        // The summary's CRC: from its start through the Footer's opcode, length and offsets.
        let mut crc = Crc32::new();
        crc.update(&s);
        crc.update(&[OP_FOOTER]);
        crc.update(&20u64.to_le_bytes());
        crc.update(&f);
        f.extend_from_slice(&crc.value().to_le_bytes());
        put_record(&mut s, OP_FOOTER, &f);
        s.extend_from_slice(MAGIC);
        self.emit(&s)?;
        self.out.flush()?;
        Ok(self.out)
    }

    fn statistics(&self) -> Vec<u8> {
        let (start, end) = self.times.unwrap_or((0, 0));
        let mut b = Vec::new();
        b.extend_from_slice(&self.counts.values().sum::<u64>().to_le_bytes());
        b.extend_from_slice(&(self.schemas.len() as u16).to_le_bytes());
        b.extend_from_slice(&(self.channels.len() as u32).to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&(self.metadata.len() as u32).to_le_bytes());
        b.extend_from_slice(&(self.chunks.len() as u32).to_le_bytes());
        b.extend_from_slice(&start.to_le_bytes());
        b.extend_from_slice(&end.to_le_bytes());
        b.extend_from_slice(&((self.counts.len() * 10) as u32).to_le_bytes());
        for (id, n) in &self.counts {
            b.extend_from_slice(&id.to_le_bytes());
            b.extend_from_slice(&n.to_le_bytes());
        }
        b
    }
}

/// The content of a ChunkIndex record.
fn chunk_index(c: &ChunkIndex) -> Vec<u8> {
    let mut b = Vec::new();
    for v in [c.start, c.end, c.offset, c.length] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&((c.message_index_offsets.len() * 10) as u32).to_le_bytes());
    for (id, o) in &c.message_index_offsets {
        b.extend_from_slice(&id.to_le_bytes());
        b.extend_from_slice(&o.to_le_bytes());
    }
    b.extend_from_slice(&c.message_index_length.to_le_bytes());
    put_str(&mut b, COMPRESSION);
    b.extend_from_slice(&c.compressed.to_le_bytes());
    b.extend_from_slice(&c.uncompressed.to_le_bytes());
    b
}
