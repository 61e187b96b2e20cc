//! Reading a recording back (what `pm_axis.recording.read` calls): the file's records in order, the chunks
//! decompressed (zstd, or uncompressed), the JSON messages of the pm-axis topics parsed into one column per
//! field, the metadata, and whether the file is complete. A file cut short (a killed run) is read up to
//! its last whole record; a chunk that is cut short ends the reading there. A whole chunk that is
//! damaged (its CRC-32 does not match, it does not decompress, or it declares an absurd size, which is
//! refused before anything is allocated) is an error naming it.

use crate::file::RecordError;
use crate::topics::{Kind, TOPICS};
use std::collections::BTreeMap;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;

/// The most fields a topic has.
pub const MAX_FIELDS: usize = 16;

/// The values of one field, in message order.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Numbers (NaN for null).
    Number(Vec<f64>),
    /// Whole numbers.
    Integer(Vec<i64>),
    /// Flags.
    Boolean(Vec<bool>),
    /// Texts (None for null).
    Text(Vec<Option<String>>),
}

impl Column {
    fn of(kind: Kind) -> Self {
        match kind {
            Kind::Number => Column::Number(Vec::new()),
            Kind::Integer => Column::Integer(Vec::new()),
            Kind::Boolean => Column::Boolean(Vec::new()),
            Kind::Text => Column::Text(Vec::new()),
        }
    }

    /// Its length.
    pub fn len(&self) -> usize {
        match self {
            Column::Number(v) => v.len(),
            Column::Integer(v) => v.len(),
            Column::Boolean(v) => v.len(),
            Column::Text(v) => v.len(),
        }
    }

    /// True when it holds no value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A recording as read.
#[derive(Debug, Default)]
pub struct Contents {
    /// Per topic index of [`TOPICS`]: one column per field, in the topic's field order.
    pub columns: Vec<Vec<Column>>,
    /// Every channel's topic, pm-axis's or not.
    pub channels: Vec<String>,
    /// The Metadata records by name.
    pub metadata: BTreeMap<String, Vec<(String, String)>>,
    /// True when the footer was reached (a clean end).
    pub complete: bool,
}

/// The largest record a reader accepts, bytes, and the most a chunk may declare compressed or
/// uncompressed; refused before anything is allocated. pm-axis closes a chunk at 4 MiB of messages (a
/// second of a run is a few hundred kB), so 64 MiB is far above any chunk it writes and far below what a
/// process under a 1 GiB address-space limit can allocate.
pub const MAX_RECORD: usize = 64 << 20;

struct State {
    out: Contents,
    /// Channel id -> index of its topic in [`TOPICS`] (None: not a pm-axis topic).
    topic_of: BTreeMap<u16, Option<usize>>,
}

impl State {
    fn record(&mut self, r: Record<'_>) {
        match r {
            Record::Channel(ch) => {
                self.topic_of
                    .insert(ch.id, TOPICS.iter().position(|t| t.name == ch.topic));
                self.out.channels.push(ch.topic);
            }
            Record::Message { header, data } => {
                if let Some(Some(t)) = self.topic_of.get(&header.channel_id) {
                    parse_message(&data, *t, &mut self.out.columns[*t]);
                }
            }
            Record::Metadata(m) => {
                self.out
                    .metadata
                    .insert(m.name, m.metadata.into_iter().collect());
            }
            Record::Footer(_) => self.out.complete = true,
            _ => {}
        }
    }
}

/// The one line that says why a file is damaged, for an error of the upstream reader.
fn damaged(e: &McapError) -> String {
    let why = match e {
        McapError::BadChunkCrc { saved, calculated } => format!(
            "a chunk's CRC-32 does not match its records ({saved:#010x} written, {calculated:#010x} read)"
        ),
        McapError::BadDataCrc { saved, calculated } => format!(
            "the data section's CRC-32 does not match ({saved:#010x} written, {calculated:#010x} read)"
        ),
        McapError::BadSummaryCrc { saved, calculated } => format!(
            "the summary's CRC-32 does not match ({saved:#010x} written, {calculated:#010x} read)"
        ),
        McapError::ChunkTooLarge(n) => {
            format!("a chunk declares {n} bytes (more than the {MAX_RECORD} a reader accepts)")
        }
        McapError::RecordTooLarge { opcode, len } => format!(
            "a record (opcode {opcode:#04x}) declares {len} bytes (more than the {MAX_RECORD} a reader accepts)"
        ),
        McapError::BadChunkLength { header, available } => format!(
            "a chunk is truncated (it declares {header} bytes of records, its record holds {available})"
        ),
        McapError::UnexpectedEoc => "a chunk is truncated (it ends inside a record)".into(),
        McapError::DecompressionError(e) => format!("a chunk does not decompress ({e})"),
        other => other.to_string(),
    };
    format!("is damaged: {why}")
}

/// Parses a flat JSON object of pm-axis's writer into the topic's columns (a field missing from the
/// message gets NaN / 0 / false / None, so every column keeps one value per message).
fn parse_message(data: &[u8], topic: usize, cols: &mut [Column]) {
    let fields = TOPICS[topic].fields;
    let text = String::from_utf8_lossy(data);
    // At most MAX_FIELDS fields per topic (checked by the topics' test).
    let mut seen = [false; MAX_FIELDS];
    let body = text.trim().trim_start_matches('{').trim_end_matches('}');
    for item in split_items(body) {
        let Some((k, v)) = item.split_once(':') else {
            continue;
        };
        let key = k.trim().trim_matches('"');
        let Some(i) = fields.iter().position(|f| f.name == key) else {
            continue;
        };
        if i >= MAX_FIELDS || seen[i] {
            continue;
        }
        seen[i] = true;
        push(&mut cols[i], Some(v.trim()));
    }
    for (i, col) in cols.iter_mut().enumerate() {
        if !seen.get(i).copied().unwrap_or(true) {
            push(col, None);
        }
    }
}

/// The `key:value` items of an object's body (commas inside strings kept).
fn split_items(body: &str) -> impl Iterator<Item = &str> {
    let mut in_str = false;
    let mut rest = Some(body);
    std::iter::from_fn(move || {
        let s = rest?;
        for (i, ch) in s.char_indices() {
            match ch {
                '"' => in_str = !in_str,
                ',' if !in_str => {
                    rest = Some(&s[i + 1..]);
                    return Some(&s[..i]);
                }
                _ => {}
            }
        }
        rest = None;
        Some(s)
    })
}

fn push(col: &mut Column, v: Option<&str>) {
    let v = v.filter(|s| *s != "null");
    match col {
        Column::Number(c) => c.push(v.and_then(|s| s.parse().ok()).unwrap_or(f64::NAN)),
        Column::Integer(c) => c.push(v.and_then(|s| s.parse().ok()).unwrap_or(0)),
        Column::Boolean(c) => c.push(v == Some("true")),
        Column::Text(c) => c.push(v.map(|s| s.trim_matches('"').to_string())),
    }
}

/// Reads the recording in `bytes` (a whole file) with the upstream reader, which checks every chunk's
/// CRC-32 before it yields the chunk's messages, the data section's and the summary's, and refuses a
/// record or chunk declaring more than [`MAX_RECORD`] bytes. Errors for a file that is not MCAP or is
/// damaged; a file that ends inside a record (a killed run) is read up to its last whole record and is
/// not [`Contents::complete`].
pub fn read(bytes: &[u8]) -> Result<Contents, RecordError> {
    if bytes.len() < 8 || &bytes[..8] != crate::mcap::MAGIC {
        return Err(RecordError("is not an MCAP file".into()));
    }
    let mut st = State {
        out: Contents {
            columns: TOPICS
                .iter()
                .map(|t| t.fields.iter().map(|f| Column::of(f.kind)).collect())
                .collect(),
            ..Contents::default()
        },
        topic_of: BTreeMap::new(),
    };
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(MAX_RECORD);
    let mut reader = LinearReader::new_with_options(options);
    let mut rest = bytes;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let n = n.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                match mcap::parse_record(opcode, data) {
                    Ok(r) => st.record(r),
                    Err(e) => return Err(RecordError(damaged(&e))),
                }
            }
            // The file ends inside a record: a killed run, read up to there.
            Err(McapError::UnexpectedEof) => break,
            Err(e) => return Err(RecordError(damaged(&e))),
        }
    }
    // Complete only with the footer and the closing magic, whole, and nothing after it.
    st.out.complete &= bytes.ends_with(crate::mcap::MAGIC);
    Ok(st.out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_fits_the_parser() {
        assert!(TOPICS.iter().all(|t| t.fields.len() <= MAX_FIELDS));
    }

    #[test]
    fn a_message_fills_every_column_and_null_reads_as_missing() {
        let t = TOPICS
            .iter()
            .position(|t| t.name == "/pm_axis/supervisor")
            .unwrap();
        let mut cols: Vec<Column> = TOPICS[t]
            .fields
            .iter()
            .map(|f| Column::of(f.kind))
            .collect();
        parse_message(
            br#"{"t":0.5,"level":3,"safe":true,"reason":"stopped","action":null}"#,
            t,
            &mut cols,
        );
        parse_message(br#"{"t":1e-3,"safe":false}"#, t, &mut cols);
        assert_eq!(cols[0], Column::Number(vec![0.5, 1e-3]));
        assert_eq!(cols[1], Column::Integer(vec![3, 0]));
        assert_eq!(cols[2], Column::Boolean(vec![true, false]));
        assert_eq!(cols[3], Column::Text(vec![Some("stopped".into()), None]));
        assert_eq!(cols[4], Column::Text(vec![None, None]));
    }

    #[test]
    fn a_file_missing_its_last_byte_is_not_complete() {
        let mut w = crate::mcap::McapWriter::new(Vec::new(), "test").unwrap();
        w.metadata("pm_axis.run", &[("version", "0")]).unwrap();
        let whole = w.finish().unwrap();
        assert!(read(&whole).unwrap().complete);
        assert!(!read(&whole[..whole.len() - 1]).unwrap().complete);
        let mut longer = whole.clone();
        longer.push(0);
        assert!(!read(&longer).unwrap().complete);
    }

    #[test]
    fn anything_but_mcap_is_refused() {
        assert!(read(b"hello world, not mcap").is_err());
        let c = read(crate::mcap::MAGIC).unwrap();
        assert!(!c.complete && c.channels.is_empty());
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::panic)]
mod damage {
    use super::read;
    use crate::mcap::McapWriter;

    /// A file of one chunk with one message, and the offset of its chunk record.
    fn file() -> (Vec<u8>, usize) {
        let mut w = McapWriter::new(Vec::new(), "test").unwrap();
        let id = w
            .add_channel("/pm_axis/command", "pm_axis.Command", "jsonschema", "{}")
            .unwrap();
        w.message(id, 1, br#"{"t":0.0,"s_l":0.5,"s_r":-0.5}"#)
            .unwrap();
        let b = w.finish().unwrap();
        // The records from the magic on: opcode, u64 length, content; the first chunk's offset.
        let mut at = 8;
        while b[at] != 0x06 {
            let n = u64::from_le_bytes(b[at + 1..at + 9].try_into().unwrap()) as usize;
            at += 9 + n;
        }
        (b, at)
    }

    #[test]
    fn a_clean_file_reads_and_a_damaged_chunk_is_an_error_not_an_allocation() {
        let (b, at) = file();
        assert!(read(&b).unwrap().complete);
        // The declared uncompressed size (after opcode, length, start and end): 64 GiB.
        let mut huge = b.clone();
        huge[at + 25..at + 33].copy_from_slice(&(64u64 << 30).to_le_bytes());
        let e = read(&huge).unwrap_err().0;
        assert!(e.contains("declares 68719476736 bytes"), "{e}");
        // The chunk's CRC.
        let mut bad = b.clone();
        bad[at + 33] ^= 0xFF;
        let e = read(&bad).unwrap_err().0;
        assert!(e.contains("CRC-32 does not match"), "{e}");
    }
}
